// The processor-in-the-loop image: the flight software's cycle (core/cycle/flight_cycle.hpp:
// the sample monitor, the mode manager, the paper scenario's controller with ControllerParams'
// defaults and the AVSC gain compiled in, the output check), with the run's [safety] policy and
// its maneuver (the trajectory's segments) read first, driven by the host over semihosting one input record at a time (a tick's input, a
// restart, a boot in the safe state: core/cycle/cycle_records.hpp), each answered with the
// cycle's output record; then the cycle's SysTick counts and stack (target/pil_format.hpp). The
// host steps it: each record is run as soon as it is read, SysTick (1 kHz) only times the steps
// (its counts within the frame) and counts the steps that cross two frame boundaries (longer than
// a frame: overruns; their counts are then modulo a frame).
//
// Command line (semihosting): NAME SAMPLES COMMANDS [RATE_HZ]. RATE_HZ, a whole number of
// hertz, is the run's control rate ([scenario] rate_hz: 250 for the classical CAN profile); by
// default ControllerParams' (the paper's 1000). The AVSC design does not depend on it.

#include <cstring>

#include "core/cycle/cycle_records.hpp"
#include "core/cycle/flight_cycle.hpp"
#include "target/board.hpp"
#include "target/pil_format.hpp"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the PIL files are little-endian");

namespace {

using namespace flexarm;
using namespace flexarm::target;
namespace sh = flexarm::target::semihosting;
namespace rec = flexarm::cycle_records;

constexpr std::size_t kCommandLine = 512;

[[noreturn]] void fail(const char* what, const char* name) {
  sh::write0("flexarm-m7: ");
  sh::write0(what);
  sh::write0(name);
  sh::write0("\n");
  sh::exit(pil::kExitBadInput);
}

// The next space-separated word of `line` from `pos`, NUL-terminated in place.
char* next_word(char* line, std::size_t& pos) {
  while (line[pos] == ' ') ++pos;
  char* word = line + pos;
  while (line[pos] != ' ' && line[pos] != '\0') ++pos;
  if (line[pos] == ' ') line[pos++] = '\0';
  return word;
}

// A whole number of hertz in [10, 10000] (the range [scenario] rate_hz takes), or 0.
std::uint32_t parse_rate_hz(const char* word) {
  std::uint32_t v = 0;
  for (const char* p = word; *p != '\0'; ++p) {
    if (*p < '0' || *p > '9' || v > 10000u) return 0;
    v = v * 10u + static_cast<std::uint32_t>(*p - '0');
  }
  return v >= 10u && v <= 10000u ? v : 0;
}

// Decimal digits of v, for the console line (no printf: nothing of stdio in the image).
const char* decimal(std::uint64_t v, char (&buf)[24]) {
  char* p = buf + sizeof buf - 1;
  *p = '\0';
  do {
    *--p = static_cast<char>('0' + v % 10u);
    v /= 10u;
  } while (v != 0u);
  return p;
}

void say(const char* label, std::uint64_t v) {
  char buf[24];
  sh::write0(label);
  sh::write0(decimal(v, buf));
}

}  // namespace

void target_main() {
  systick_start();
  char line[kCommandLine] = {};
  if (!sh::command_line(line, sizeof line - 1)) fail("no semihosting command line", "");
  std::size_t pos = 0;
  next_word(line, pos);  // the program's name
  const char* in_path = next_word(line, pos);
  const char* out_path = next_word(line, pos);
  const char* rate_word = next_word(line, pos);
  if (*in_path == '\0' || *out_path == '\0')
    fail("usage: NAME SAMPLES COMMANDS [RATE_HZ] on the semihosting command line", "");
  static ControllerParams params;  // the paper scenario (static: its maneuver table, 1.4 KB, off the stack)
  if (*rate_word != '\0') {
    const std::uint32_t rate_hz = parse_rate_hz(rate_word);
    if (rate_hz == 0) fail("RATE_HZ is not a whole number of hertz in [10, 10000]: ", rate_word);
    params.scenario.rate_hz = static_cast<double>(rate_hz);
  }
  const int in = sh::open(in_path, sh::Mode::kReadBinary);
  if (in < 0) fail("cannot open the samples file ", in_path);
  const int out = sh::open(out_path, sh::Mode::kWriteBinary);
  if (out < 0) fail("cannot create the commands file ", out_path);

  rec::Word policy_words[rec::kPolicyWords];
  std::size_t got_policy = 0;
  SafetyPolicy policy;
  if (!sh::read_exact(in, policy_words, sizeof policy_words, got_policy) || got_policy != sizeof policy_words ||
      !rec::decode_policy(policy_words, policy))
    fail("no valid policy record at the start of ", in_path);
  static rec::Word maneuver_words[rec::kManeuverWords];  // static: 1.4 KB off the stack
  std::size_t got_maneuver = 0;
  if (!sh::read_exact(in, maneuver_words, sizeof maneuver_words, got_maneuver) ||
      got_maneuver != sizeof maneuver_words || !rec::decode_maneuver(maneuver_words, params.scenario.maneuver))
    fail("no valid maneuver record after the policy in ", in_path);
  static FlightCycle cycle(params, compiled_avsc_gain(), policy);  // static: it holds params' copy
  CycleInput input;
  const std::uint64_t header[pil::kHeaderWords] = {pil::kHeaderMagic, compiled_avsc_design_hash(),
                                                   avsc_design_hash(params.avsc_design), rec::kInputWords,
                                                   rec::kOutputWords};
  if (!sh::write_all(out, header, sizeof header)) fail("cannot write ", out_path);

  pil::Trailer trailer;
  trailer.counts_min = ~std::uint64_t{0};
  const std::uintptr_t loop_sp = stack_pointer();
  stack_paint();  // the construction above is not the step's
  for (;;) {
    rec::Word raw[rec::kInputWords];
    std::size_t got = 0;
    if (!sh::read_exact(in, raw, sizeof raw, got)) fail("cannot read ", in_path);
    if (got == 0) break;
    if (got != sizeof raw) fail("a partial input record at the end of ", in_path);
    rec::Op op;
    if (!rec::decode_input(raw, op, input)) fail("not an input record (core/cycle/cycle_records.hpp) in ", in_path);
    if (op == rec::Op::kStep) {
      const std::uint32_t f0 = systick_frames(), v0 = systick_value();
      cycle.step(input);
      const std::uint32_t v1 = systick_value(), f1 = systick_frames();
      const std::uint64_t counts = systick_elapsed(v0, v1);  // a cycle longer than a frame is an overrun
      ++trailer.steps;
      trailer.counts_total += counts;
      trailer.counts_max = counts > trailer.counts_max ? counts : trailer.counts_max;
      trailer.counts_min = counts < trailer.counts_min ? counts : trailer.counts_min;
      trailer.overruns += f1 - f0 > 1u ? 1u : 0u;  // two frame boundaries crossed: longer than a frame
    } else if (op == rec::Op::kRestart) {
      cycle.restart(input.tick);
    } else if (op == rec::Op::kBootSafe) {
      cycle.boot_safe();
    } else {
      cycle.set_policy(input.tick, input.age.oldest_tick);  // kSetPolicy (cycle_records.hpp)
    }
    rec::Word out_words[rec::kOutputWords];
    rec::encode_output(cycle, out_words);
    if (!sh::write_all(out, out_words, sizeof out_words)) fail("cannot write ", out_path);
  }
  const std::uintptr_t low = stack_low_water();
  trailer.core_clock_hz = kCoreClockHz;
  trailer.stack_size = stack_top() - stack_bottom();
  trailer.stack_used = stack_top() - low;
  trailer.step_stack = loop_sp - low;
  if (trailer.steps == 0) trailer.counts_min = 0;
  if (!sh::write_all(out, &trailer, sizeof trailer)) fail("cannot write ", out_path);
  sh::close(out);
  sh::close(in);
  say("flexarm-m7: ", trailer.steps);
  say(" steps, SysTick counts per step max ", trailer.counts_max);
  say(", stack below the loop ", trailer.step_stack);
  say(" of ", trailer.stack_size);
  sh::write0(" bytes\n");
  sh::exit(pil::kExitOk);
}
