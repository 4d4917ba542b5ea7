// The one main() of the benchmark suites (each bench_*.cpp only registers benchmarks).
#include <benchmark/benchmark.h>

BENCHMARK_MAIN();
