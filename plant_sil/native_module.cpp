// flexarm_native: the in-process run of flexarm_sim (sim_run.hpp, the same code) as a Python
// extension, for campaigns of many runs: no process, no log file. Each channel's messages come
// back as their LCM encodings concatenated, the bytes flexarm_sim logs
// (tools/flexarm_py/runs/native_sim.py decodes them). The GIL is released while the run computes.

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "drivers/cycle_stats_json.hpp"
#include "sim_run.hpp"

namespace py = pybind11;

namespace {

// A bad configuration, duration or override: the message flexarm_sim exits 2 with.
class ConfigurationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct NativeRun {
  flexarm::SimStop stop;
  long long ticks = 0;
  double wall_s = 0.0;
  std::vector<std::uint8_t> run_info;
  flexarm::PayloadBuffers payloads;
  std::string safety_json;  // the flight cycle's counters (drivers/cycle_stats_json.hpp)
};

// The run, without the GIL (no Python object is touched).
void run(const flexarm::SimRequest& req, double duration_s, const std::string& git_commit,
         const std::string& tool_versions, NativeRun& out) {
  if (!(duration_s > 0.0) || duration_s > 1e5)
    throw ConfigurationError("--duration: a positive number of seconds (at most 1e5), got " +
                             std::to_string(duration_s));
  flexarm::SimSetup setup;
  if (const std::string why = flexarm::configure_sim(req, setup); !why.empty()) throw ConfigurationError(why);
  flexarm::ClosedLoop loop(setup.plant, setup.ctrl, setup.gain.gain, setup.safety);
  if (!loop.ok()) throw ConfigurationError(loop.error());
  const flexarm::run_info_t info = flexarm::sim_run_info(setup, git_commit, tool_versions);
  out.run_info.resize(static_cast<std::size_t>(info.getEncodedSize()));
  info.encode(out.run_info.data(), 0, info.getEncodedSize());
  const long long n_ticks = flexarm::sim_ticks(setup, duration_s);
  out.payloads.reserve(n_ticks);
  flexarm::ProgressReport quiet("sim", n_ticks, setup.plant.scenario.rate_hz, -1, true);
  const auto wall0 = std::chrono::steady_clock::now();
  out.stop = flexarm::run_sim_loop(loop, setup.ctrl, setup.plant.scenario, n_ticks, quiet, out.payloads);
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  out.ticks = loop.tick();
  out.safety_json = flexarm::safety_json(loop.cycle()).dump();
}

py::bytes bytes_of(const std::vector<std::uint8_t>& v) {
  return py::bytes(reinterpret_cast<const char*>(v.data()), v.size());
}

py::dict simulate(const std::string& config_toml, const std::optional<std::string>& gain_table, double duration_s,
                  const std::optional<std::string>& controller, const std::optional<std::string>& switching,
                  const std::optional<std::string>& avsc, const std::string& config_name,
                  const std::string& git_commit, const std::string& tool_versions) {
  flexarm::SimRequest req;
  req.config_text = config_toml;
  req.config_name = config_name;
  req.gain_table = gain_table;
  req.controller = controller.value_or("");
  req.switching = switching.value_or("");
  req.avsc = avsc.value_or("");
  NativeRun r;
  {
    py::gil_scoped_release unlocked;
    run(req, duration_s, git_commit, tool_versions, r);
  }
  py::dict channels;
  for (std::size_t i = 0; i < flexarm::PayloadBuffers::kChannels.size(); ++i)
    channels[flexarm::PayloadBuffers::kChannels[i]] = bytes_of(r.payloads.payloads(i));
  py::dict result;
  result["exit_code"] = r.stop.code;
  result["status"] = r.stop.code == flexarm::kExitOk ? std::string("completed") : r.stop.why;
  result["ticks"] = r.ticks;
  result["wall_s"] = r.wall_s;
  result["run_info"] = bytes_of(r.run_info);
  result["channels"] = channels;
  result["safety"] = r.safety_json;
  return result;
}

}  // namespace

PYBIND11_MODULE(flexarm_native, m) {
  m.doc() = "The in-process closed loop of flexarm_sim (plant_sil/sim_run.hpp), without a process or a log.";
  py::register_exception<ConfigurationError>(m, "ConfigurationError", PyExc_ValueError);
  m.def("simulate", &simulate, py::arg("config_toml"), py::arg("gain_table"), py::arg("duration_s"),
        py::arg("controller") = py::none(), py::arg("switching") = py::none(), py::arg("avsc") = py::none(),
        py::kw_only(), py::arg("config_name") = "the configuration", py::arg("git_commit") = "unknown",
        py::arg("tool_versions") = "",
        "Runs the closed loop for duration_s. config_toml: the TOML document (\"\": the built-in "
        "defaults); gain_table: a gain table's JSON text (tools/flexarm gains) or None for the "
        "compiled-in gain. Returns exit_code (flexarm_sim's: 0, or 5 when the plant diverged), "
        "status (\"completed\" or why it stopped), ticks, wall_s, run_info (the encoded run info) "
        "channels (per channel the concatenated encoded messages) and safety (the flight cycle's counters, "
        "as JSON text: flexarm_sim's sim_info.json \"safety\"). A bad configuration raises "
        "ConfigurationError (a ValueError) with flexarm_sim's message.");
}
