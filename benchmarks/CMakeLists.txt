# Google Benchmark micro-benchmarks (one executable, every benchmarks/*.cpp).
find_package(benchmark REQUIRED)
file(GLOB LENSLET_BENCHMARK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(lenslet_benchmarks ${LENSLET_BENCHMARK_SOURCES})
target_link_libraries(lenslet_benchmarks PRIVATE lenslet_pipeline
  benchmark::benchmark lenslet_warnings lenslet_options)
