#pragma once
// The flight computer's process (flexarm_firmware), wired: its command line, its
// configuration ([scenario], [controller], [transport], the AVSC gain: compiled in or --gain),
// the control transport (LCM, or the arm's CAN bus with LCM as the telemetry downlink), the
// one executive, and the stats file at stop. SIGINT/SIGTERM stop it at a tick boundary
// (platform/signals.hpp): the last telemetry batch and the stats file are still written.
// Exit codes (platform/exit_codes.hpp): 0 stopped normally (the plant's STOP), 2 bad
// configuration or arguments, 3 peer lost, 4 transport error (or the image's cycle failed,
// --cycle-image), 6 interrupted, 7 the stats file could not be written.

#include <string>

namespace flexarm {

struct FirmwareArgs {
  std::string config, clock = "lockstep", transport, lcm_url, controller, switching, avsc, stats,
      git_commit = "unknown";
  std::string gain;  // a gain table for a design other than the compiled-in one (config/gain_table.hpp)
  bool check_config = false;  // validate the configuration and the gain, exit 0 (or 2), start nothing
  double peer_timeout_s = -1.0;
  int cpu = -1;
  double inject_load_us = 0.0;  // test hook (LCM): busy-wait this long in every inject_every-th cycle
  int inject_every = 0;
  long long run_id = 0;  // the run's identity (drivers/lcm/run_identity.hpp); 0: started by hand
  bool restarted = false;  // started again by the supervisor after an injected restart ([[faults.process]])
  // The flight cycle on the Cortex-M7 image under QEMU (fsw/image_cycle.hpp): its ELF, and QEMU.
  std::string cycle_image, qemu = "qemu-system-arm";
};

// Reads argv into args. Returns -1 to go on, else the exit code (usage printed).
int parse_firmware_args(int argc, char** argv, FirmwareArgs& args);

// Boots and runs the flight software; returns the exit code.
int run_firmware(const FirmwareArgs& args);

}  // namespace flexarm
