include(GoogleTest)

function(flexarm_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main flexarm_options)
  gtest_discover_tests(${name} PROPERTIES LABELS "cpp;${ARG_LABELS}" DISCOVERY_TIMEOUT 60)
endfunction()

flexarm_gtest(test_plant_physics SOURCES test_plant_physics.cpp LIBS flexarm_plant)
