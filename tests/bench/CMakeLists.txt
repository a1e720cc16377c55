# Benchmarks (STYLE §13): built with -DPHOTONGATE_BUILD_BENCH=ON, never part of the test run.
# Added by tests/CMakeLists.txt, or by the top-level CMakeLists.txt when the tests are off.
find_package(benchmark REQUIRED)

add_executable(bench_sim_pulse bench_sim_pulse.cpp)
target_link_libraries(bench_sim_pulse PRIVATE photongate_sim GDAL::GDAL TBB::tbb benchmark::benchmark)
target_include_directories(bench_sim_pulse PRIVATE ${PHOTONGATE_INCLUDE_ROOT})
target_compile_definitions(bench_sim_pulse PRIVATE
  PHOTONGATE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PHOTONGATE_GIT_COMMIT="${PHOTONGATE_GIT_COMMIT}")

add_executable(bench_products_filters bench_products_filters.cpp)
target_link_libraries(bench_products_filters PRIVATE photongate_products benchmark::benchmark)
target_include_directories(bench_products_filters PRIVATE ${PHOTONGATE_INCLUDE_ROOT})
