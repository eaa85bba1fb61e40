# Writes OUT (a header with the git commit and dirty flag) at every build, touching it only when
# the content changes, so a rebuilt binary always names the commit it was built from.
execute_process(COMMAND git -C ${SOURCE_DIR} rev-parse --short=12 HEAD
                OUTPUT_VARIABLE commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
execute_process(COMMAND git -C ${SOURCE_DIR} status --porcelain --untracked-files=no
                OUTPUT_VARIABLE status OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT commit)
  set(commit "unknown")
endif()
if(status)
  set(dirty 1)
else()
  set(dirty 0)
endif()
set(content "#define TUNEBENCH_GIT_COMMIT \"${commit}\"\n#define TUNEBENCH_GIT_DIRTY \"${dirty}\"\n")
if(EXISTS ${OUT})
  file(READ ${OUT} old)
endif()
if(NOT "${old}" STREQUAL "${content}")
  file(WRITE ${OUT} "${content}")
endif()
