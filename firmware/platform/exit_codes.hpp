#pragma once
// The exit codes of the flexarm run processes (flexarm_firmware, flexarm_plant_sil,
// flexarm_sim) and of `tools/flexarm run`, one meaning each. The Python twin is
// tools/flexarm_py/exit_codes.py; tests/py/test_exit_codes.py holds the two equal and checks
// that docs/sil.md lists each one. Freestanding: constants only.

namespace flexarm {

inline constexpr int kExitOk = 0;                // the run completed
inline constexpr int kExitToolError = 1;         // the front door (tools/flexarm) failed: its message says why
inline constexpr int kExitBadConfiguration = 2;  // bad configuration, arguments or usage: nothing ran
inline constexpr int kExitPeerLost = 3;          // the peer process went silent for the peer timeout
inline constexpr int kExitTransport = 4;         // the LCM or CAN transport failed (or the image's cycle: --cycle-image)
inline constexpr int kExitPlantDiverged = 5;     // the plant state became non-finite
inline constexpr int kExitInterrupted = 6;       // SIGINT or SIGTERM: stopped at a tick boundary, files written
inline constexpr int kExitIo = 7;                // a file (log, stats) could not be written completely
inline constexpr int kExitRequirementsFail = 8;  // the run completed but failed its requirements (front door)
inline constexpr int kExitCrashed = 9;           // a process died of a signal nobody injected (front door)
inline constexpr int kExitRunsLost = 10;         // a campaign: runs failed to run (front door)

}  // namespace flexarm
