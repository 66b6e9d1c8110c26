#pragma once
// SIGINT and SIGTERM as a request to stop (both processes of the SIL and the in-process
// harness): the handler only sets a flag (sig_atomic_t); the loops read it at tick boundaries
// and in their blocking waits, stop there, flush the last telemetry, write their stats and
// log, and exit with kExitInterrupted (platform/exit_codes.hpp). Reading the flag neither
// allocates nor locks, so the executive's loop may poll it every tick.

#include <csignal>

namespace flexarm {

// Installs the handler for SIGINT and SIGTERM (sigaction, no SA_RESTART: a blocking wait
// returns EINTR and its caller looks at the flag) and blocks both in the calling thread, so
// that the threads started next (LCM's receive thread) inherit the block and a signal always
// interrupts the thread that runs the loop. Call once at boot, before any thread starts.
void install_stop_signal_handlers();

// Unblocks both in the calling thread (a signal that came meanwhile is delivered now). Call
// in the loop's thread once the helper threads exist (after the transports are open).
void unblock_stop_signals();

// The flag: 0, or the number of the first stop signal received.
const volatile std::sig_atomic_t& stop_signal_flag();

inline bool stop_signalled() { return stop_signal_flag() != 0; }

// "SIGINT", "SIGTERM" or "a signal" for the flag's value (messages).
const char* stop_signal_name();

// Tests: as if the signal had arrived (also lets a test clear it with 0).
void set_stop_signal_for_test(int signum);

}  // namespace flexarm
