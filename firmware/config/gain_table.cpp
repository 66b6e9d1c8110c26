#include "config/gain_table.hpp"

#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "drivers/lcm/run_info.hpp"

namespace flexarm {
namespace {

std::uint64_t bits_of(double v) {
  std::uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

void fnv_bytes(std::uint64_t& h, std::uint64_t v) {
  for (int byte = 0; byte < 8; ++byte) {  // little-endian byte order, fixed
    h ^= (v >> (8 * byte)) & 0xffu;
    h *= 0x100000001b3ull;
  }
}

bool parse_hex16(const std::string& s, std::uint64_t& out) {
  if (s.size() != 16) return false;
  std::uint64_t v = 0;
  for (char c : s) {
    int d;
    if (c >= '0' && c <= '9') d = c - '0';
    else if (c >= 'a' && c <= 'f') d = c - 'a' + 10;
    else return false;
    v = (v << 4) | static_cast<std::uint64_t>(d);
  }
  out = v;
  return true;
}

const char* const kHowToMake =
    "the front door (tools/flexarm run, sim, compare, replay) designs and passes it; by hand: "
    "tools/flexarm gains --config <the configuration> --out GAIN.json, then --gain GAIN.json";

}  // namespace

std::uint64_t gain_table_hash(std::uint64_t design_hash, const AvscGain& G) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  fnv_bytes(h, design_hash);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 4; ++c) fnv_bytes(h, bits_of(G(r, c)));
  return h;
}

std::string gain_bits_text(const AvscGain& G) {
  std::string s;
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 4; ++c) s += (s.empty() ? "" : ",") + hex16(bits_of(G(r, c)));
  return s;
}

bool parse_gain_bits(const std::string& text, AvscGain& out) {
  if (text.size() != 8 * 16 + 7) return false;
  AvscGain G;
  for (int i = 0; i < 8; ++i) {
    if (i > 0 && text[static_cast<std::size_t>(i) * 17 - 1] != ',') return false;
    std::uint64_t b;
    if (!parse_hex16(text.substr(static_cast<std::size_t>(i) * 17, 16), b)) return false;
    double v;
    std::memcpy(&v, &b, sizeof v);
    if (!std::isfinite(v)) return false;
    G(i / 4, i % 4) = v;
  }
  out = G;
  return true;
}

bool parse_gain_table(const std::string& json_text, const std::string& where, std::uint64_t want_design_hash,
                      AvscGain& out, ConfigErrors& errors) {
  const nlohmann::json j = nlohmann::json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    errors.add(where, "not a JSON object (a gain table written by tools/flexarm gains)");
    return false;
  }
  auto text_of = [&](const char* key, std::string& v) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_string()) {
      errors.add(where, std::string("no \"") + key + "\" text (written by tools/flexarm gains)");
      return false;
    }
    v = it->get<std::string>();
    return true;
  };
  std::string design_text, bits_text, table_text;
  if (!text_of("design_hash", design_text) || !text_of("gain_bits", bits_text) || !text_of("table_hash", table_text))
    return false;
  std::uint64_t design = 0, table = 0;
  AvscGain G;
  if (!parse_hex16(design_text, design) || !parse_hex16(table_text, table)) {
    errors.add(where, "design_hash and table_hash must be 16 lower-case hex digits");
    return false;
  }
  if (!parse_gain_bits(bits_text, G)) {
    errors.add(where, "gain_bits must be 8 comma-separated 16-hex-digit IEEE-754 patterns of finite numbers");
    return false;
  }
  if (gain_table_hash(design, G) != table) {
    errors.add(where, "table_hash " + table_text + " does not match its design hash and gain (" +
                          hex16(gain_table_hash(design, G)) + "): the table was edited or damaged");
    return false;
  }
  if (design != want_design_hash) {
    errors.add(where, "is the gain of AVSC design " + design_text + ", but the configuration's design (W, R, modal "
                      "model of [controller.lqr] and [controller.arm]) hashes to " + hex16(want_design_hash) +
                      "; " + kHowToMake);
    return false;
  }
  out = G;
  return true;
}

bool resolve_avsc_gain(const ControllerParams& p, const std::string& gain_path, ResolvedGain& out,
                       ConfigErrors& errors) {
  const std::uint64_t want = avsc_design_hash(p.avsc_design);
  if (gain_path.empty()) {
    if (want != compiled_avsc_design_hash()) {
      errors.add("controller.lqr", "the AVSC design (W, R, modal model of [controller.lqr] and [controller.arm]) "
                                   "hashes to " + hex16(want) + ", but the gain compiled into this build is of design " +
                                   hex16(compiled_avsc_design_hash()) + ": give its gain table with --gain FILE (" +
                                   kHowToMake + ")");
      return false;
    }
    out = ResolvedGain{compiled_avsc_gain(), want, true};
    return true;
  }
  std::ifstream in(gain_path, std::ios::binary);
  if (!in) {
    errors.add("--gain", gain_path + ": cannot open: " + std::strerror(errno));
    return false;
  }
  std::ostringstream text;
  text << in.rdbuf();
  return resolve_avsc_gain_text(p, text.str(), "--gain " + gain_path, out, errors);
}

bool resolve_avsc_gain_text(const ControllerParams& p, const std::string& table_text, const std::string& where,
                            ResolvedGain& out, ConfigErrors& errors) {
  const std::uint64_t want = avsc_design_hash(p.avsc_design);
  AvscGain G;
  if (!parse_gain_table(table_text, where, want, G, errors)) return false;
  out = ResolvedGain{G, want, false};
  return true;
}

}  // namespace flexarm
