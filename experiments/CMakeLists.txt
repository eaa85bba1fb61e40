# experiments/: configuration, result files and the `tunebench` command-line program.
add_library(tunebench_experiments
  config/config.cc
  config/suggest.cc
  setup/setup.cc
  io/atomic_file.cc
  io/figures.cc
  io/manifest.cc
  io/trace_csv.cc
  io/gzip.cc
  io/progress.cc
  commands/compare.cc
  commands/compare_controllers.cc
  commands/gradient.cc
  commands/reproduce.cc
  commands/simulate.cc
  commands/tuners.cc
  commands/reference.cc
  commands/program.cc
  commands/report.cc
  commands/flags.cc
  studies/compare_controllers.cc
  studies/coco.cc
  studies/compare_report.cc
  studies/compare_tuners.cc
  studies/graded_run.cc
  studies/run_records.cc
  external/session.cc
  external/protocol.cc
  commands/external.cc
  suite/problems.cc
  suite/truth.cc
  suite/reference.cc
  ${CMAKE_CURRENT_BINARY_DIR}/generated/shipped_reference.cc
  suite/landscape.cc
  studies/reproduce.cc
  studies/verdict.cc
  sweep/sweep.cc
  sweep/tuning_run.cc
  commands/sweep.cc
)
target_include_directories(tunebench_experiments PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tunebench_experiments
  PUBLIC tunebench_lib tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json CLI11::CLI11 TBB::tbb
  PRIVATE tunebench_warnings NLopt::nlopt ZLIB::ZLIB)
target_link_libraries(tunebench_experiments PUBLIC tunebench_tuners)

# Build facts for result manifests: the git commit and dirty flag are refreshed at every build.
add_custom_target(tunebench_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.h
          -P ${PROJECT_SOURCE_DIR}/cmake/write_build_info.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.h
  COMMENT "tunebench: recording the git commit")
add_dependencies(tunebench_experiments tunebench_build_info)
target_include_directories(tunebench_experiments PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
set_source_files_properties(io/manifest.cc PROPERTIES COMPILE_DEFINITIONS
  "TUNEBENCH_VERSION=\"${PROJECT_VERSION}\";TUNEBENCH_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\"")

set_source_files_properties(io/figures.cc studies/run_records.cc PROPERTIES COMPILE_DEFINITIONS
  "TUNEBENCH_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\"")

# The shipped references (experiments/suite/reference.h), compiled in so that every clone and
# every working folder grades on the same J_ref and J*; editing the JSON re-runs cmake.
set(TUNEBENCH_REFERENCE_JSON ${CMAKE_CURRENT_SOURCE_DIR}/suite/reference/suite-reference.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${TUNEBENCH_REFERENCE_JSON})
file(READ ${TUNEBENCH_REFERENCE_JSON} TUNEBENCH_REFERENCE_TEXT)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/shipped_reference.cc
  CONTENT "namespace tunebench {\nextern const char* const kShippedReferenceJson;\nconst char* const kShippedReferenceJson = R\"tb_reference(@TUNEBENCH_REFERENCE_TEXT@)tb_reference\";\n}\n"
  @ONLY)

add_executable(tunebench main.cc)
target_link_libraries(tunebench PRIVATE tunebench_experiments tunebench_warnings)
set_target_properties(tunebench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
