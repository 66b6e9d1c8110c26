add_library(flexarm_plant STATIC
  plant.cpp)
target_include_directories(flexarm_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_plant PUBLIC flexarm_model)
