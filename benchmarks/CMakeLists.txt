# Google Benchmark micro-benchmarks (one executable, every benchmarks/*.cpp).
find_package(benchmark REQUIRED)
file(GLOB LENSLET_BENCHMARK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(lenslet_benchmarks ${LENSLET_BENCHMARK_SOURCES})
# lenslet_hal_kinect2: the colour JPEG decoder (kinect2_color_decode_bench.cpp).
target_link_libraries(lenslet_benchmarks PRIVATE lenslet_pipeline lenslet_hal_kinect2
  benchmark::benchmark lenslet_warnings lenslet_options)
