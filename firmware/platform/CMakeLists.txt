# Services every process shares and no control law knows: clock, rate group, real-time
# setup, command line, the TOML reader, the JSON writer,
# the exit codes, the stop signals, the process faults and the progress reports.
add_library(flexarm_platform STATIC
  clock.cpp
  command_line.cpp
  config_reader.cpp
  json_file.cpp
  process_fault.cpp
  progress.cpp
  rate_group.cpp
  signals.cpp)
target_include_directories(flexarm_platform PUBLIC "${PROJECT_SOURCE_DIR}/firmware")
target_link_libraries(flexarm_platform PUBLIC tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json flexarm_options)
