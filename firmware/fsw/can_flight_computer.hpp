#pragma once
// The flight computer on the arm's CAN bus: the one executive (executive.hpp) over the CAN
// adapter (can_link.hpp). Its safe state, hold and heartbeat supervision are the mode
// manager's and the link's; this class only wires them and gathers their counters.

#include <cstdint>

#include "config/transport_config.hpp"
#include "fsw/can_link.hpp"
#include "fsw/executive.hpp"

namespace flexarm {

struct CanFcOptions {
  bool realtime = false;
  double peer_timeout_s = kDefaultPeerTimeoutS;  // no node frame for this long: stop with an error
  double collect_phase = 0.6;                  // real time: compute at the latest this fraction of a period after SYNC
  std::int64_t hold_ticks = SafetyPolicy{}.hold_ticks;        // [safety] (mode_manager.hpp)
  std::int64_t recover_ticks = SafetyPolicy{}.recover_ticks;
  std::int64_t heartbeat_timeout_ticks = CanLink::kDefaultHeartbeatTimeoutTicks;  // [transport.can] at the rate
  ProcessFaultInjector* faults = nullptr;      // [[faults.process]] of the firmware, or nullptr
};

// Every counter of the flight computer, as its stats file and the tests see them.
struct CanFcStats : ExecutiveStats, CanLinkStats, ModeStats {
  MonitorStats monitor;
};

class CanFlightComputer {
 public:
  // bus: the FC's view of the arm's bus. telemetry: the downlink, or nullptr.
  // safety: the plausibility limits; its hold and recovery times come with the options.
  CanFlightComputer(const ControllerParams& params, const AvscGain& gain, can::CanBus& bus, can::Profile p,
                    TelemetryLink* telemetry, const SafetyPolicy& safety = SafetyPolicy{})
      : link_(bus, p, params.scenario.rate_hz), exec_(params, gain, link_, telemetry, safety) {}

  void boot() { link_.boot(); }
  // [safety] on_peer_restart (docs/sil.md, "Restart"): resynchronize with a restarted plant
  // (true) or stop (false, the default). Init time.
  void set_resync_on_restart(bool resync) {
    link_.set_resync_on_restart(resync);
    exec_.set_resync_on_restart(resync);
  }
  // Started again mid-run (--restarted): it joins the running nodes at the tick their START
  // names, in the safe state, and its first good samples recover. Init time.
  void start_again() {
    link_.set_started_again(true);
    exec_.start_in_safe_state();
  }
  void set_run_token(std::uint8_t token) { link_.set_run_token(token); }
  bool wait_for_start(double timeout_s) { return link_.wait_for_start(timeout_s); }
  ExecutiveExit run(const CanFcOptions& opts);
  // One lockstep tick (exposed for tests): SYNC k, collect until complete or TICK_DONE k (or
  // timeout_us), compute, send. False on timeout, STOP or a bus error.
  bool lockstep_tick(std::int64_t k, std::int64_t timeout_us, const CanFcOptions& opts) {
    apply(opts);
    return exec_.lockstep_tick(k, timeout_us);
  }

  bool stop_requested() const { return link_.stop_requested(); }
  bool in_safe_state() const { return exec_.in_safe_state(); }
  CanFcStats stats() const;
  const CanLink& link() const { return link_; }
  const can::SampleAssembler& assembler() const { return link_.assembler(); }
  const can::E2eRx& e2e_other() const { return link_.e2e_other(); }
  std::int64_t start_tick() const { return link_.start_tick(); }
  const ActuatorCommand& last_command() const { return exec_.last_command(); }

 private:
  void apply(const CanFcOptions& opts) {
    link_.set_heartbeat_timeout(opts.heartbeat_timeout_ticks);
    exec_.set_policy(opts.hold_ticks, opts.recover_ticks);
  }

  CanLink link_;
  FlightExecutive exec_;
};

}  // namespace flexarm
