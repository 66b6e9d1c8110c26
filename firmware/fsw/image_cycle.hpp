#pragma once
// The flight cycle on the Cortex-M7 image (firmware/target/pil_main.cpp) under QEMU mps2-an500,
// as the executive's cycle (fsw/cycle_runner.hpp): `flexarm_firmware --cycle-image ELF`, behind
// `tools/flexarm pil run`. The host firmware keeps everything else (the LCM link and its
// protocol, message faults, telemetry, stats); each of the cycle's operations goes to the image
// as an input record through a named pipe and its output record comes back through another
// (core/cycle/cycle_records.hpp, target/pil_format.hpp), so the image computes every command,
// mode change and telemetry record of the run with the flight CPU's arithmetic.
//
// boot() starts QEMU and hands the image the run's [safety] policy and its maneuver (the
// trajectory's segments, core/control/scenario.hpp); the image's header must name
// the host's AVSC gain design and record sizes. The image flies ControllerParams' defaults at the
// host's control rate (a whole number of hertz) on the run's maneuver; the firmware refuses any
// other law, or a circle other than the paper's. An image
// that dies, answers garbage or stays silent for kAnswerTimeoutS is the cycle's failure(): the
// executive ends the run (ExecutiveExit::kCycleFailed).
// After boot() nothing allocates: each operation is one write and one read.

#include <sys/types.h>

#include <cstdint>
#include <string>

#include "core/cycle/cycle_records.hpp"
#include "fsw/cycle_runner.hpp"
#include "target/pil_format.hpp"

namespace flexarm {

// The image's figures, from its trailer (target/pil_format.hpp), for the stats file.
struct ImageCycleStats {
  std::int64_t operations = 0;  // input records sent (steps, restarts, ...)
  std::int64_t steps = 0;       // of them, ticks stepped (the trailer's)
  std::int64_t counts_total = 0;
  std::int64_t counts_max = 0;
  std::int64_t counts_min = 0;
  std::int64_t overruns = 0;
  std::int64_t core_clock_hz = 0;
  std::int64_t stack_size = 0;
  std::int64_t stack_used = 0;
  std::int64_t step_stack = 0;

  template <class F> void visit_fields(F&& f) const {
    f("operations", operations);
    f("steps", steps);
    f("counts_total", counts_total);
    f("counts_max", counts_max);
    f("counts_min", counts_min);
    f("overruns", overruns);
    f("core_clock_hz", core_clock_hz);
    f("stack_size", stack_size);
    f("stack_used", stack_used);
    f("step_stack", step_stack);
  }
};

class ImageCycle final : public CycleRunner {
 public:
  static constexpr double kAnswerTimeoutS = 5.0;  // one step takes well under a millisecond under QEMU

  // params: the host's (the image's must match); gain_design_hash: the AVSC design the host flies.
  ImageCycle(const ControllerParams& params, const SafetyPolicy& safety, std::uint64_t gain_design_hash);
  ~ImageCycle() override;

  // Starts `qemu` (a program on PATH, or a path) on the image and checks its header; may allocate.
  bool boot(const std::string& image, const std::string& qemu, std::string& err);
  // The end of the run: the image writes its trailer and exits 0. False with the reason otherwise.
  bool finish(std::string& err);
  const ImageCycleStats& stats() const { return stats_; }

  const CycleOutput& step(const CycleInput& in) override;
  const CycleOutput& restart(std::int64_t k) override;
  void boot_safe() override;
  void set_policy(std::int64_t hold_ticks, std::int64_t recover_ticks) override;
  Mode mode() const override { return rec_.mode; }
  const ModeStats& mode_stats() const override { return rec_.mode_stats; }
  const MonitorStats& monitor_stats() const override { return rec_.monitor_stats; }
  const ControllerTelemetry& telemetry() const override { return rec_.telemetry; }
  const ActuatorCommand& controller_command() const override { return rec_.controller_command; }
  const ActuatorCommand& last_command() const override { return rec_.output.command; }
  const ControllerParams& params() const override { return params_; }
  const char* failure() const override { return failed_ ? failure_ : nullptr; }

 private:
  // Sends one input record and takes the image's answer; false (and failure()) if it cannot.
  bool exchange(const cycle_records::Word (&in)[cycle_records::kInputWords]);
  const CycleOutput& run(cycle_records::Op op, const CycleInput& in);
  // Reads exactly n bytes within the answer timeout; false with failure() set.
  bool read_exact(void* buf, std::size_t n, const char* what);
  void fail(const char* what);
  bool qemu_alive();
  void close_all();

  ControllerParams params_;
  SafetyPolicy safety_;
  std::uint64_t gain_design_hash_;
  cycle_records::CycleRecord rec_;
  ImageCycleStats stats_;
  std::string dir_, samples_, commands_, console_;  // the named pipes and QEMU's console, in dir_
  pid_t qemu_ = -1;
  int status_ = 0;  // QEMU's wait status, once it has exited
  int out_fd_ = -1;
  int in_fd_ = -1;
  bool failed_ = false;
  char failure_[512] = {};
};

}  // namespace flexarm
