#pragma once
// The AVSC gain a controller runs with (init time only). The firmware compiles in the gain of
// one design (FLEXARM_GAINS_CONFIG, default config/paper.toml: what an embedded target flies).
// Any other [controller.lqr] / [controller.arm] design runs from a gain table that
// `tools/flexarm gains` wrote and the front door passes with --gain: loaded and checked once
// at boot, so the step stays allocation-free and the controller takes a plain matrix either way.
//
// A gain table is JSON with (besides P, poles, design, ...):
//   "design_hash": hex16 of avsc_design_hash (which design it is the gain of),
//   "gain_bits":   the 2x4 gain, row-major, as 8 comma-separated hex16 IEEE-754 bit patterns
//                  (exact: no decimal round trip),
//   "table_hash":  hex16 FNV-1a 64 over the design hash and the 8 gain bit patterns, each as
//                  8 little-endian bytes (an edited or truncated table is refused).

#include <cstdint>
#include <string>

#include "config/controller_config.hpp"
#include "core/control/avsc.hpp"

namespace flexarm {

struct ResolvedGain {
  AvscGain gain = AvscGain::Zero();
  std::uint64_t design_hash = 0;
  bool compiled = true;  // the compiled-in gain; false: from the table
};

// The gain for p's AVSC design: the table at gain_path when given (it must be of that design),
// else the compiled-in gain (it must be of that design). False with errors naming what to do.
bool resolve_avsc_gain(const ControllerParams& p, const std::string& gain_path, ResolvedGain& out,
                       ConfigErrors& errors);
// The same for a gain table given as its text (where: its name in messages).
bool resolve_avsc_gain_text(const ControllerParams& p, const std::string& table_text, const std::string& where,
                            ResolvedGain& out, ConfigErrors& errors);

// A gain table's text (where: its name in messages), checked against want_design_hash.
bool parse_gain_table(const std::string& json_text, const std::string& where, std::uint64_t want_design_hash,
                      AvscGain& out, ConfigErrors& errors);

// The "gain_bits" text of G, and back (false if it is not 8 hex16 patterns of finite numbers).
std::string gain_bits_text(const AvscGain& G);
bool parse_gain_bits(const std::string& text, AvscGain& out);

// table_hash of a design hash and a gain.
std::uint64_t gain_table_hash(std::uint64_t design_hash, const AvscGain& G);

}  // namespace flexarm
