# Google Benchmark suite behind `tools/flexarm bench`.
add_executable(flexarm_bench bench_plant.cpp)
target_link_libraries(flexarm_bench PRIVATE flexarm_plant benchmark::benchmark_main flexarm_options)
