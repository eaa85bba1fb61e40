# lib/: models, constraints, controllers and the closed-loop experiment.
add_library(tunebench_lib
  core/random.cc
  model/two_link_manipulator.cc
  model/two_link_constraints.cc
  model/uncertainty.cc
  control/controller.cc
  control/udwadia_kalaba.cc
  control/robust_controller.cc
  control/arc_controller.cc
  sim/scenario.cc
  sim/trace.cc
  sim/experiment.cc
  sim/cost.cc
  sim/batch.cc
)
target_include_directories(tunebench_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tunebench_lib PUBLIC Eigen3::Eigen Boost::headers fmt::fmt
                      PRIVATE tunebench_warnings TBB::tbb)  # TBB: sim/batch.cc

# The experiment loop moves 2-to-4-element vectors between virtual calls (M, Q, q̈, the RK4
# stages). GCC's SLP vectoriser turns the consumers of those into 16-byte loads of values the
# callee has just stored as two 8-byte scalars, and each such load stalls on store forwarding:
# turning it off for these files makes the general loop ~13% faster (bench/; the manipulator's
# Dynamics reads q as one such packet). It does not change results: SLP never reorders a
# floating-point operation, only packs independent ones.
set_source_files_properties(sim/experiment.cc model/two_link_manipulator.cc PROPERTIES
                            COMPILE_OPTIONS "$<$<CXX_COMPILER_ID:GNU>:-fno-tree-slp-vectorize>")
