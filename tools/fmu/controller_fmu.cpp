// The controller FMU's unit (linked into flexarm_controller.so of both FMI versions).
#include "controller_unit.hpp"

std::unique_ptr<flexarm::fmu::Unit> flexarm::fmu::make_unit() { return std::make_unique<ControllerUnit>(); }
