# tuners/: the Problem (the counted door to experiments), the Tuner interface, and the tuners.
# NLopt (Debian libnlopt-cxx-dev) for the derivative-free baselines of SPEC §7.
find_package(NLopt REQUIRED)

add_library(tunebench_tuners
  problem.cc
  batch.cc
  tuner.cc
  registry.cc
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

# pagmo2 population-based tuners (tuners/pagmo/): CMA-ES (IPOP), xNES, self-adaptive DE, PSO.
# Debian libpagmo-dev 2.18 exports Pagmo::pagmo (it brings Boost.Serialization and Eigen).
find_package(Pagmo REQUIRED)
target_sources(tunebench_tuners PRIVATE pagmo/pagmo_tuner.cc)
target_link_libraries(tunebench_tuners PRIVATE Pagmo::pagmo)

# Bayesian optimisation (tuners/bo/): a Gaussian process on Eigen, NLopt for its
# hyper-parameters and the acquisition.
target_sources(tunebench_tuners PRIVATE bo/gaussian_process.cc bo/bo_tuner.cc)
