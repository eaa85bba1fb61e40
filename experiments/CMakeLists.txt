# experiments/: configuration, result files and the `tunebench` command-line program.
add_library(tunebench_experiments
  config/config.cc
  io/atomic_file.cc
  io/figures.cc
  io/manifest.cc
  io/trace_csv.cc
  commands/compare.cc
  commands/compare_controllers.cc
  commands/gradient.cc
  commands/reproduce.cc
  commands/simulate.cc
  commands/tuners.cc
  studies/compare_controllers.cc
  studies/compare_tuners.cc
  studies/landscape.cc
  studies/reproduce.cc
  sweep/sweep.cc
  sweep/tuning_run.cc
  tuner_registry.cc
  commands/sweep.cc
)
target_include_directories(tunebench_experiments PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tunebench_experiments
  PUBLIC tunebench_lib tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json CLI11::CLI11 TBB::tbb
  PRIVATE tunebench_warnings)
target_link_libraries(tunebench_experiments PUBLIC tunebench_tuners)

# Build facts for result manifests.
execute_process(COMMAND git -C ${PROJECT_SOURCE_DIR} status --porcelain --untracked-files=no
                OUTPUT_VARIABLE _tb_status OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(_tb_status)
  set(_tb_dirty 1)
else()
  set(_tb_dirty 0)
endif()
set_source_files_properties(io/manifest.cc PROPERTIES COMPILE_DEFINITIONS
  "TUNEBENCH_VERSION=\"${PROJECT_VERSION}\";TUNEBENCH_GIT_COMMIT=\"${TUNEBENCH_GIT_COMMIT}\";TUNEBENCH_GIT_DIRTY=\"${_tb_dirty}\";TUNEBENCH_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\"")

set_source_files_properties(io/figures.cc PROPERTIES COMPILE_DEFINITIONS
  "TUNEBENCH_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\"")

add_executable(tunebench main.cc)
target_link_libraries(tunebench PRIVATE tunebench_experiments tunebench_warnings)
set_target_properties(tunebench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
