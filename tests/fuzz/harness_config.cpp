// Fuzz harness: a configuration file as the two processes read it (TOML, docs/model.md's
// parameters): the text is parsed once (ConfigDocument::load_string, what
// load_config_document does after reading the file), then
//  - the firmware's readers (firmware_app.cpp, configure()): [controller] with [scenario],
//    [transport], the CAN rate check, the outage ticks, the compiled AVSC gain check;
//  - the plant's readers (sil_main.cpp, configure()): [scenario] and [plant], [transport],
//    the same checks, then the initial state of the scenario;
// and, when both accept it, boot-time use of the values: the plant and its sensors are built,
// the first sample is measured and the controller built from the configuration takes one step.
// Properties: nothing throws out of the readers; what they accept is in the documented ranges.
// Accepted: both processes would boot with it.

#include <cmath>
#include <string>

#include "config/controller_config.hpp"
#include "config/gain_table.hpp"
#include "config/transport_config.hpp"
#include "core/control/avsc.hpp"
#include "core/control/composite_controller.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "fuzz_target.hpp"
#include "platform/config_reader.hpp"
#include "plant.hpp"
#include "plant_config.hpp"
#include "sensors.hpp"

namespace flexarm::fuzz {
namespace {

bool transport_in_range(const TransportConfig& t) {
  return (t.kind == "lcm" || t.kind == "can") && t.peer_timeout_s >= 0.01 && t.peer_timeout_s <= 3600.0 &&
         t.telemetry_batch >= 1 && t.telemetry_batch <= kMaxTelemetryBatch;
}

bool firmware_accepts(const ConfigDocument& doc) {
  ControllerParams params;
  TransportConfig transport;
  ConfigErrors errors;
  read_controller_config(doc.root(), params, errors);
  read_transport_config(doc.root(), transport, errors);
  if (transport.kind == "can") check_can_rate(transport.can, params.scenario.rate_hz, errors);
  set_can_ticks(transport.can, params.scenario.rate_hz);
  ResolvedGain gain;
  if (errors.ok()) resolve_avsc_gain(params, "", gain, errors);
  if (!errors.ok()) {
    FUZZ_CHECK(!errors.joined().empty());
    return false;
  }
  FUZZ_CHECK(std::isfinite(params.scenario.rate_hz) && params.scenario.rate_hz >= 10.0 &&
             params.scenario.rate_hz <= 10000.0);
  FUZZ_CHECK(transport_in_range(transport));
  return true;
}

bool plant_accepts(const ConfigDocument& doc, PlantConfig& cfg, PlantState& state) {
  TransportConfig transport;
  ConfigErrors errors;
  read_plant_config(doc.root(), cfg, errors);
  read_transport_config(doc.root(), transport, errors);
  if (transport.kind == "can") check_can_rate(transport.can, cfg.scenario.rate_hz, errors);
  set_can_ticks(transport.can, cfg.scenario.rate_hz);
  if (!errors.ok()) return false;
  FUZZ_CHECK(transport_in_range(transport));
  std::string err;
  return make_initial_state(cfg, state, err);
}

// Boot with the configuration: plant, sensors, the first sample, one controller step.
void boot_with(const ConfigDocument& doc, const PlantConfig& cfg, const PlantState& state) {
  ControllerParams params;
  ConfigErrors errors;
  read_controller_config(doc.root(), params, errors);
  FUZZ_CHECK(errors.ok());
  const Plant plant(cfg.params);
  SensorModel sensors(cfg.sensors);
  SensorSample sample;
  sensors.measure(plant, state, 0, 0.0, sample);
  const CompositeController controller(params, compiled_avsc_gain());
  ControllerState cs;
  ActuatorCommand cmd;
  ControllerTelemetry tm;
  controller.step(cs, sample, cmd, tm);
}

}  // namespace

bool fuzz_one(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  ConfigDocument doc;
  ConfigErrors parse_errors;
  if (!doc.load_string(text, parse_errors)) {
    FUZZ_CHECK(!parse_errors.ok());
    return false;
  }
  FUZZ_CHECK(doc.text() == text);
  const bool firmware = firmware_accepts(doc);
  PlantConfig cfg;
  PlantState state;
  const bool plant = plant_accepts(doc, cfg, state);
  if (firmware && plant) boot_with(doc, cfg, state);
  return firmware && plant;
}

}  // namespace flexarm::fuzz
