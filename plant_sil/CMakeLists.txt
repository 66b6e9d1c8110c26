# Truth model of the SIL: plant dynamics, sensors, configuration.
add_library(flexarm_plant STATIC
  plant.cpp
  sensors.cpp
  plant_config.cpp)
target_include_directories(flexarm_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_plant PUBLIC flexarm_model flexarm_config)

# Open-loop driver behind `tools/flexarm plant`.
add_executable(flexarm_plant_open open_loop_main.cpp)
target_link_libraries(flexarm_plant_open PRIVATE flexarm_plant)
