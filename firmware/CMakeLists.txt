# The firmware, one folder per layer; each layer links only the layers below it (README,
# "Architecture"; tests/py/test_layers.py enforces it on the includes):
#   core      model + control laws + composite step (freestanding: Eigen and the C++ library)
#   platform  clock, rate group, real-time setup, command line, TOML reader, JSON writer
#   drivers   the LCM bus and the CAN bus backends (with the SIL's fault-injecting decorator)
#   config    the configuration file read into the parameter structs of the layers below
#   fsw       the flight software: one executive over either transport, telemetry, main
add_subdirectory(core)
add_subdirectory(platform)
add_subdirectory(drivers)
add_subdirectory(config)
add_subdirectory(fsw)
