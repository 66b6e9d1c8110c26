# The buses: LCM (messages of lcm_types/) and the arm's CAN bus (docs/can.md).
add_library(flexarm_lcm_bus STATIC lcm/lcm_bus.cpp lcm/run_info.cpp lcm/run_identity.cpp lcm/message_faults.cpp)
target_include_directories(flexarm_lcm_bus PUBLIC "${PROJECT_SOURCE_DIR}/firmware")
set_source_files_properties(lcm/run_info.cpp PROPERTIES COMPILE_DEFINITIONS "FLEXARM_VERSION=\"${PROJECT_VERSION}\"")
find_package(ZLIB REQUIRED)  # crc32 of the control messages (lcm/message_crc.hpp)
target_link_libraries(flexarm_lcm_bus PUBLIC flexarm_control flexarm_lcm_types flexarm_platform ZLIB::ZLIB)

add_subdirectory(can)
