find_package(benchmark REQUIRED)
add_executable(wtsim_bench_core bench_core.cpp)
target_link_libraries(wtsim_bench_core PRIVATE wtsim_core benchmark::benchmark)
