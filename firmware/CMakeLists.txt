# Onboard model shared with the plant (same equations, nominal parameters).
add_library(flexarm_model STATIC
  model/arm_model.cpp
  model/inverse_kinematics.cpp)
target_include_directories(flexarm_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_model PUBLIC Eigen3::Eigen flexarm_options)

# Validated TOML configuration (init time only).
add_library(flexarm_config STATIC
  config/config_reader.cpp
  config/scenario_config.cpp)
target_include_directories(flexarm_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_config PUBLIC Eigen3::Eigen tomlplusplus::tomlplusplus flexarm_options)
