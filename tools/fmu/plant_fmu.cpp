// The plant FMU's unit (linked into flexarm_plant.so of both FMI versions).
#include "plant_unit.hpp"

std::unique_ptr<flexarm::fmu::Unit> flexarm::fmu::make_unit() { return std::make_unique<PlantUnit>(); }
