# tuners/: the Problem (the counted door to experiments), the Tuner interface, and the tuners.
# NLopt (Debian libnlopt-cxx-dev) for the derivative-free baselines of SPEC §7.
find_package(NLopt REQUIRED)

add_library(tunebench_tuners
  problem.cc
  tuner.cc
  ift/ift_gradient.cc
  ift/ift_tuner.cc
  nlopt/nlopt_tuner.cc
  random_search/random_search_tuner.cc
  spsa/spsa_tuner.cc
)
target_include_directories(tunebench_tuners PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tunebench_tuners PUBLIC tunebench_lib PRIVATE tunebench_warnings NLopt::nlopt)

# Ceres least-squares baseline (tuners/ceres/, SPEC §7).
find_package(Ceres REQUIRED)
target_sources(tunebench_tuners PRIVATE ceres/ceres_tuner.cc)
target_link_libraries(tunebench_tuners PUBLIC Ceres::ceres)
