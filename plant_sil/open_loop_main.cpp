// flexarm_plant_open: drives the plant open loop from a command table and writes the state
// at every tick. Front end: `tools/flexarm plant` (see --help there).
//
//   flexarm_plant_open --commands CMD.csv --duration T --out STATE.csv [--config FILE]
//                      [--no-disturbances]
//
// CMD.csv: header t,tau1,tau2,tau3,fm1,fm2,uj; t strictly increasing from 0; the last row
// with t <= t_k is held over the whole tick [t_k, t_k+1).

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "platform/command_line.hpp"
#include "plant_config.hpp"

namespace {

struct CommandRow {
  double t;
  flexarm::PlantInput in;
};

int fail(const std::string& msg) {
  std::fprintf(stderr, "flexarm plant: error: %s\n", msg.c_str());
  return 2;
}

bool parse_double(const std::string& s, double& v) {
  if (s.empty()) return false;
  const char* b = s.c_str();
  char* end = nullptr;
  errno = 0;
  v = std::strtod(b, &end);
  while (*end == ' ' || *end == '\t' || *end == '\r') ++end;
  return errno == 0 && *end == '\0' && std::isfinite(v);
}

bool read_commands(const std::string& path, std::vector<CommandRow>& rows, std::string& err) {
  std::ifstream f(path);
  if (!f) {
    err = path + ": cannot open";
    return false;
  }
  std::string line;
  if (!std::getline(f, line)) {
    err = path + ": empty file (expected header t,tau1,tau2,tau3,fm1,fm2,uj)";
    return false;
  }
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line != "t,tau1,tau2,tau3,fm1,fm2,uj") {
    err = path + ":1: header must be exactly 't,tau1,tau2,tau3,fm1,fm2,uj', got '" + line + "'";
    return false;
  }
  int lineno = 1;
  while (std::getline(f, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    const std::string where = path + ":" + std::to_string(lineno) + ": ";
    if (cells.size() != 7) {
      err = where + "expected 7 values, got " + std::to_string(cells.size());
      return false;
    }
    double v[7];
    for (int i = 0; i < 7; ++i) {
      if (!parse_double(cells[static_cast<size_t>(i)], v[i])) {
        err = where + "value " + std::to_string(i + 1) + " '" + cells[static_cast<size_t>(i)] + "' is not a finite number";
        return false;
      }
    }
    CommandRow r;
    r.t = v[0];
    r.in.tau_Nm = flexarm::Vec3(v[1], v[2], v[3]);
    r.in.fm_N = flexarm::Vec2(v[4], v[5]);
    r.in.uj_N = v[6];
    if (rows.empty() && r.t != 0.0) {
      err = where + "the first row must have t = 0";
      return false;
    }
    if (!rows.empty() && !(r.t > rows.back().t)) {
      err = where + "t must be strictly increasing";
      return false;
    }
    rows.push_back(r);
  }
  if (rows.empty()) {
    err = path + ": no command rows";
    return false;
  }
  return true;
}

void usage(FILE* out) {
  std::fprintf(out,
               "usage: flexarm_plant_open --commands CMD.csv --duration T --out STATE.csv\n"
               "                          [--config FILE] [--no-disturbances]\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::string commands, out_path, config;
  double duration = -1.0;
  bool no_dist = false;
  flexarm::CommandLine cl;
  cl.text("--commands", &commands, "a file");
  cl.text("--out", &out_path, "a file");
  cl.text("--config", &config, "a file");
  cl.number("--duration", &duration, 0.0, 1e6, "a positive number of seconds");
  cl.toggle("--no-disturbances", &no_dist);
  if (const int code = cl.parse_for_main(argc, argv, usage, fail); code >= 0) return code;
  if (commands.empty() || out_path.empty() || duration < 0.0) {
    usage(stderr);
    return fail("--commands, --duration and --out are required");
  }

  flexarm::PlantConfig cfg;
  flexarm::ConfigErrors errors;
  if (!flexarm::load_plant_config(config, cfg, errors))
    return fail("invalid configuration " + (config.empty() ? std::string("(defaults)") : config) + ":\n" + errors.joined());
  if (no_dist) cfg.params.disturbances.enabled = false;

  std::vector<CommandRow> rows;
  std::string err;
  if (!read_commands(commands, rows, err)) return fail(err);

  flexarm::PlantState s;
  if (!flexarm::make_initial_state(cfg, s, err)) return fail(err);
  const flexarm::Plant plant(cfg.params);

  FILE* out = std::fopen(out_path.c_str(), "w");
  if (!out) return fail(out_path + ": cannot write: " + std::strerror(errno));
  std::fprintf(out,
               "t,xb,yb,thb,th1,th2,th3,eta1,eta2,sj,xb_dot,yb_dot,thb_dot,th1_dot,th2_dot,th3_dot,eta1_dot,eta2_dot,"
               "sj_dot,xc,yc,thc,contact_force_N,energy_J,work_actuators_J,work_nonconservative_J,px,py,Lz\n");
  const long long n_ticks = std::llround(duration * cfg.scenario.rate_hz);
  const double tol = 1e-9 * cfg.scenario.tick_s();
  size_t row = 0;
  flexarm::PlantOutputs o;
  for (long long k = 0;; ++k) {
    const double t = cfg.scenario.tick_time(k);
    plant.outputs(s, o);
    std::fprintf(out, "%.17g", t);
    for (int i = 0; i < flexarm::kNqPlant; ++i) std::fprintf(out, ",%.17g", s.q(i));
    for (int i = 0; i < flexarm::kNqPlant; ++i) std::fprintf(out, ",%.17g", s.qd(i));
    std::fprintf(out, ",%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", o.payload_pose(0),
                 o.payload_pose(1), o.payload_pose(2), o.contact_force_N, o.kinetic_energy_J + o.potential_energy_J,
                 s.work_actuators_J, s.work_nonconservative_J, o.momentum(0), o.momentum(1), o.momentum(2));
    if (k == n_ticks) break;
    while (row + 1 < rows.size() && rows[row + 1].t <= t + tol) ++row;
    plant.step(s, rows[row].in, k);
    if (!s.q.allFinite() || !s.qd.allFinite()) {
      std::fclose(out);
      return fail("state became non-finite at t = " + std::to_string(t) + " s (inputs too large?)");
    }
  }
  if (std::fclose(out) != 0) return fail(out_path + ": write failed");
  return 0;
}
