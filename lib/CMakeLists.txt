# lib/: models, constraints, controllers and the closed-loop experiment.
add_library(tunebench_lib
  core/random.cc
  model/two_link_manipulator.cc
  model/two_link_constraints.cc
  model/uncertainty.cc
  control/controller.cc
  control/udwadia_kalaba.cc
  control/robust_controller.cc
  sim/scenario.cc
  sim/trace.cc
  sim/experiment.cc
  sim/cost.cc
)
target_include_directories(tunebench_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tunebench_lib PUBLIC Eigen3::Eigen Boost::headers fmt::fmt
                      PRIVATE tunebench_warnings)
