#pragma once
// Where the executive's flight cycle (core/cycle/flight_cycle.hpp) runs: in this process
// (InProcessCycle, every host's default) or on the Cortex-M7 image under QEMU
// (fsw/image_cycle.hpp, `flexarm_firmware --cycle-image`, behind `tools/flexarm pil run`). The
// executive hands either the same tick's input and takes the same output; the link, the fault
// injection, the telemetry and the stats stay the host's.
// After construction (and boot) nothing allocates, locks or throws.

#include <cstdint>

#include "core/cycle/flight_cycle.hpp"

namespace flexarm {

class CycleRunner {
 public:
  CycleRunner() = default;
  CycleRunner(const CycleRunner&) = delete;
  CycleRunner& operator=(const CycleRunner&) = delete;
  virtual ~CycleRunner() = default;

  // FlightCycle's operations and what it reports after them.
  virtual const CycleOutput& step(const CycleInput& in) = 0;
  virtual const CycleOutput& restart(std::int64_t k) = 0;
  virtual void boot_safe() = 0;
  virtual void set_policy(std::int64_t hold_ticks, std::int64_t recover_ticks) = 0;
  virtual Mode mode() const = 0;
  virtual const ModeStats& mode_stats() const = 0;
  virtual const MonitorStats& monitor_stats() const = 0;
  virtual const ControllerTelemetry& telemetry() const = 0;
  virtual const ActuatorCommand& controller_command() const = 0;
  virtual const ActuatorCommand& last_command() const = 0;
  // The host's controller parameters (a remote cycle's are checked equal to them at boot).
  virtual const ControllerParams& params() const = 0;
  // Why the cycle can no longer run (a remote one's target died or stopped answering), or nullptr.
  virtual const char* failure() const { return nullptr; }
};

class InProcessCycle final : public CycleRunner {
 public:
  InProcessCycle(const ControllerParams& params, const AvscGain& gain, const SafetyPolicy& safety)
      : cycle_(params, gain, safety) {}

  const CycleOutput& step(const CycleInput& in) override { return cycle_.step(in); }
  const CycleOutput& restart(std::int64_t k) override { return cycle_.restart(k); }
  void boot_safe() override { cycle_.boot_safe(); }
  void set_policy(std::int64_t hold_ticks, std::int64_t recover_ticks) override {
    cycle_.set_policy(hold_ticks, recover_ticks);
  }
  Mode mode() const override { return cycle_.mode(); }
  const ModeStats& mode_stats() const override { return cycle_.mode_stats(); }
  const MonitorStats& monitor_stats() const override { return cycle_.monitor_stats(); }
  const ControllerTelemetry& telemetry() const override { return cycle_.telemetry(); }
  const ActuatorCommand& controller_command() const override { return cycle_.controller_command(); }
  const ActuatorCommand& last_command() const override { return cycle_.last_command(); }
  const ControllerParams& params() const override { return cycle_.params(); }

 private:
  FlightCycle cycle_;
};

}  // namespace flexarm
