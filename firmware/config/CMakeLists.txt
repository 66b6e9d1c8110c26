# The configuration file (init time only): validated TOML read into the plain parameter
# structs of core and drivers; unknown keys and out-of-range values are errors naming the key.
add_library(flexarm_config STATIC
  scenario_config.cpp
  controller_config.cpp
  gain_table.cpp
  transport_config.cpp
  safety_config.cpp
  message_fault_config.cpp
  process_fault_config.cpp
  flood_fault_config.cpp
  can_backend.cpp)
target_include_directories(flexarm_config PUBLIC "${PROJECT_SOURCE_DIR}/firmware")
target_link_libraries(flexarm_config PUBLIC flexarm_control flexarm_platform flexarm_lcm_bus flexarm_can)
