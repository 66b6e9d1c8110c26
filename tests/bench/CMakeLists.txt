# Google Benchmark suite behind `tools/flexarm bench`.
add_executable(flexarm_bench bench_plant.cpp bench_controller.cpp bench_reproducible_math.cpp)
target_link_libraries(flexarm_bench PRIVATE flexarm_closed_loop flexarm_fsw benchmark::benchmark_main flexarm_options)

# Deterministic cost (instructions per step) under callgrind.
add_executable(flexarm_cost cost_main.cpp)
target_link_libraries(flexarm_cost PRIVATE flexarm_closed_loop flexarm_fsw flexarm_options)

# The LCM ceiling of a lockstep pair: two processes that only answer each other (lcm_pingpong.cpp).
add_executable(flexarm_lcm_pingpong lcm_pingpong.cpp)
target_link_libraries(flexarm_lcm_pingpong PRIVATE flexarm_lcm_bus flexarm_options)
