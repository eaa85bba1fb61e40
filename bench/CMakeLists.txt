# bench/: Google Benchmark suite for the experiment loop (the unit of cost of every tuner) and the
# tuners' own time outside experiments.
#
#   ./build/bench/tunebench_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only
#   ./build/bench/tunebench_bench --benchmark_format=json > bench.json   # compare across commits
#   ./build/bench/tunebench_bench --benchmark_filter='Canonical|Hand|Arc' --benchmark_repetitions=7 \
#       --benchmark_enable_random_interleaving=true --benchmark_report_aggregates_only  # RESULTS.md
find_package(benchmark REQUIRED)

add_executable(tunebench_bench experiment_benchmark.cc bo_benchmark.cc grading_benchmark.cc
               kdl_benchmark.cc external_benchmark.cc checks_benchmark.cc)
target_link_libraries(tunebench_bench PRIVATE tunebench_experiments tunebench_lib tunebench_tuners
                      tunebench_warnings benchmark::benchmark benchmark::benchmark_main)
