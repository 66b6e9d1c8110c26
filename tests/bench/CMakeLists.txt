# Google Benchmark suite behind `tools/flexarm bench`.
add_executable(flexarm_bench bench_plant.cpp bench_controller.cpp bench_reproducible_math.cpp)
target_link_libraries(flexarm_bench PRIVATE flexarm_closed_loop flexarm_fsw benchmark::benchmark_main flexarm_options)

# Deterministic cost (instructions per step) under callgrind.
add_executable(flexarm_cost cost_main.cpp)
target_link_libraries(flexarm_cost PRIVATE flexarm_closed_loop flexarm_fsw flexarm_options)

# The LCM ceiling of a lockstep pair: two processes that only answer each other (lcm_pingpong.cpp).
add_executable(flexarm_lcm_pingpong lcm_pingpong.cpp)
target_link_libraries(flexarm_lcm_pingpong PRIVATE flexarm_lcm_bus flexarm_options)

# The FMUs' doStep through the FMI 3.0 C interface, when they are built (tools/fmu).
if(TARGET flexarm_fmu_units)
  target_sources(flexarm_bench PRIVATE bench_fmu.cpp)
  target_link_libraries(flexarm_bench PRIVATE flexarm_fmu_units ${CMAKE_DL_LIBS})
  target_include_directories(flexarm_bench PRIVATE ${FLEXARM_FMI_HEADERS})
  target_compile_definitions(flexarm_bench PRIVATE FLEXARM_FMU_DIR="${PROJECT_BINARY_DIR}/fmu")
  add_dependencies(flexarm_bench flexarm_fmu3_plant flexarm_fmu3_controller)
  target_link_libraries(flexarm_cost PRIVATE flexarm_fmu_units ${CMAKE_DL_LIBS})
  target_include_directories(flexarm_cost PRIVATE ${FLEXARM_FMI_HEADERS})
  target_compile_definitions(flexarm_cost PRIVATE FLEXARM_FMU_DIR="${PROJECT_BINARY_DIR}/fmu")
  add_dependencies(flexarm_cost flexarm_fmu3_plant flexarm_fmu3_controller)
endif()
