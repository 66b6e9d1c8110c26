// flexarm_pil_can_commands: the commands of the Cortex-M7 image as the arm's actuator nodes
// decode them over CAN. Behind
// `tools/flexarm pil replay` of a CAN run, whose log records the command the nodes applied
// (FLEXARM_COMMAND): each command of the image goes through the flight computer's packing and the
// nodes' CommandAssembler (can_round_trip.hpp, the code flexarm_replay passes the host's replayed
// commands through), in the file's order, before flexarm_py/target/replay.py compares it with the recorded one.
//
//   flexarm_pil_can_commands --profile fd|classic --rate-hz HZ IN OUT
//
// IN and OUT are command records, 9 little-endian 8-byte words each: tick (int64), t_s,
// tau_Nm[3], fm_N[2], uj_N (float64), mode (int64: 0 normal, 1 safe); the records of the image's
// commands file (flexarm_py/target/replay.py reads them off it). OUT is IN with every record's t_s, tau_Nm, fm_N, uj_N
// and mode replaced by the decoded command's. Exit 0, or 2 with the reason (bad arguments, a file
// that is not whole records, a command the assembler refuses).

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "can_round_trip.hpp"
#include "platform/command_line.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitBadInput = 2;
constexpr std::size_t kCommandWords = 9;

int fail(const std::string& msg) {
  std::fprintf(stderr, "flexarm_pil_can_commands: error: %s\n", msg.c_str());
  return kExitBadInput;
}

void usage(FILE* out) {
  std::fprintf(out,
               "usage: flexarm_pil_can_commands --profile fd|classic --rate-hz HZ IN OUT\n"
               "  Writes OUT: the command records of IN (9 little-endian words each: tick, t_s,\n"
               "  tau_Nm[3], fm_N[2], uj_N, mode) as the actuator nodes decode them over CAN\n"
               "  (pack_command, CommandAssembler), in IN's order.\n");
}

// Little-endian words (the host this runs on is x86-64 or AArch64 Linux: little-endian).
double f64(std::uint64_t w) {
  double d;
  std::memcpy(&d, &w, sizeof d);
  return d;
}
std::uint64_t u64(double d) {
  std::uint64_t w;
  std::memcpy(&w, &d, sizeof w);
  return w;
}

std::string read_words(const std::string& path, std::vector<std::uint64_t>& w) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return path + ": " + std::strerror(errno);
  std::uint64_t x;
  while (std::fread(&x, sizeof x, 1, f) == 1) w.push_back(x);
  const bool bad = std::ferror(f) != 0 || std::fgetc(f) != EOF;  // a read error or a partial word
  std::fclose(f);
  if (bad || w.size() % kCommandWords != 0)
    return path + ": not whole command records of " + std::to_string(kCommandWords * 8) + " bytes";
  return "";
}

std::string write_words(const std::string& path, const std::vector<std::uint64_t>& w) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return path + ": " + std::strerror(errno);
  const bool ok = std::fwrite(w.data(), sizeof w[0], w.size(), f) == w.size();
  if (std::fclose(f) != 0 || !ok) return path + ": write failed";
  return "";
}

}  // namespace

int main(int argc, char** argv) {
  std::string profile_name, in, out;
  double rate_hz = 0.0;
  flexarm::CommandLine cl;
  cl.choice("--profile", &profile_name, {"fd", "classic"});
  cl.number("--rate-hz", &rate_hz, 1.0, 1e5, "the control rate [Hz]");
  std::vector<std::string> files;
  cl.positional(&files, 2, "IN OUT");
  if (const int code = cl.parse_for_main(argc, argv, usage, fail); code >= 0) return code;
  flexarm::can::Profile profile;
  if (files.size() != 2 || !flexarm::can::parse_profile(profile_name.c_str(), profile) || rate_hz <= 0.0) {
    usage(stderr);
    return fail("--profile, --rate-hz, IN and OUT are required");
  }
  std::vector<std::uint64_t> w;
  if (const std::string why = read_words(files[0], w); !why.empty()) return fail(why);
  flexarm::replay::CommandRoundTrip codec(profile, rate_hz);
  const std::size_t records = w.size() / kCommandWords;
  for (std::size_t i = 0; i < records; ++i) {
    std::uint64_t* r = &w[i * kCommandWords];
    flexarm::ActuatorCommand c;
    c.tick = static_cast<std::int64_t>(r[0]);
    c.t_s = f64(r[1]);
    for (int j = 0; j < 3; ++j) c.tau_Nm[j] = f64(r[2 + j]);
    for (int j = 0; j < 2; ++j) c.fm_N[j] = f64(r[5 + j]);
    c.uj_N = f64(r[7]);
    const auto mode = static_cast<std::int64_t>(r[8]);
    if (mode != 0 && mode != 1)
      return fail(files[0] + ": the command of tick " + std::to_string(c.tick) + " has mode " + std::to_string(mode) +
                  " (0 normal, 1 safe)");
    c.mode = mode == 0 ? flexarm::ActuatorMode::kNormal : flexarm::ActuatorMode::kSafe;
    if (!codec.round_trip(c.tick, c))
      return fail("the CAN codec (" + profile_name + ") refused the image's command of tick " + std::to_string(c.tick));
    r[1] = u64(c.t_s);
    for (int j = 0; j < 3; ++j) r[2 + j] = u64(c.tau_Nm[j]);
    for (int j = 0; j < 2; ++j) r[5 + j] = u64(c.fm_N[j]);
    r[7] = u64(c.uj_N);
    r[8] = static_cast<std::uint64_t>(static_cast<std::int64_t>(c.mode));
  }
  if (const std::string why = write_words(files[1], w); !why.empty()) return fail(why);
  return kExitOk;
}
