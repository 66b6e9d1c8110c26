#include "fsw/image_cycle.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "core/control/avsc.hpp"
#include "platform/clock.hpp"

extern char** environ;

namespace flexarm {
namespace {

namespace rec = cycle_records;

// QEMU's board and instruction clock for the image (tools/flexarm_py/target/replay.py runs it the
// same way for `pil replay`; tests/py/test_pil.py holds the two equal).
constexpr const char* kMachine = "mps2-an500";
constexpr const char* kIcount = "shift=0";

void sleep_ms(int ms) { ::poll(nullptr, 0, ms); }

}  // namespace

ImageCycle::ImageCycle(const ControllerParams& params, const SafetyPolicy& safety, std::uint64_t gain_design_hash)
    : params_(params), safety_(safety), gain_design_hash_(gain_design_hash) {}

ImageCycle::~ImageCycle() {
  if (qemu_ > 0 && qemu_alive()) {
    ::kill(qemu_, SIGKILL);
    ::waitpid(qemu_, &status_, 0);
  }
  close_all();
  for (const std::string* f : {&samples_, &commands_, &console_})
    if (!f->empty()) ::unlink(f->c_str());
  if (!dir_.empty()) ::rmdir(dir_.c_str());
}

void ImageCycle::close_all() {
  if (out_fd_ >= 0) ::close(out_fd_);
  if (in_fd_ >= 0) ::close(in_fd_);
  out_fd_ = in_fd_ = -1;
}

bool ImageCycle::qemu_alive() {
  if (qemu_ <= 0) return false;
  const pid_t r = ::waitpid(qemu_, &status_, WNOHANG);
  if (r == 0) return true;
  qemu_ = -1;
  return false;
}

void ImageCycle::fail(const char* what) {
  if (failed_) return;
  failed_ = true;
  // The last line QEMU and the image wrote to the console says why, when they said anything.
  char tail[256] = "(no output)";
  if (std::FILE* f = std::fopen(console_.c_str(), "r")) {
    char line[256];
    while (std::fgets(line, sizeof line, f) != nullptr)
      if (line[0] != '\n') std::memcpy(tail, line, sizeof tail);
    std::fclose(f);
    tail[std::strcspn(tail, "\n")] = '\0';
  }
  char ended[48] = "";
  if (!qemu_alive() && WIFEXITED(status_)) std::snprintf(ended, sizeof ended, ", QEMU exited %d", WEXITSTATUS(status_));
  if (!qemu_alive() && WIFSIGNALED(status_)) std::snprintf(ended, sizeof ended, ", QEMU killed by signal %d", WTERMSIG(status_));
  std::snprintf(failure_, sizeof failure_, "the Cortex-M7 image: %s%s; console: %s", what, ended, tail);
}

bool ImageCycle::boot(const std::string& image, const std::string& qemu, std::string& err) {
  const double rate = params_.scenario.rate_hz;
  if (!(rate >= 10.0 && rate <= 10000.0) || std::floor(rate) != rate) {
    err = "--cycle-image: the image runs at a whole number of hertz in [10, 10000]; [scenario] rate_hz is " +
          std::to_string(rate);
    return false;
  }
  if (::access(image.c_str(), R_OK) != 0) {
    err = "--cycle-image " + image + ": " + std::strerror(errno);
    return false;
  }
  ::signal(SIGPIPE, SIG_IGN);  // an image that died is a failed write, not the end of the firmware
  const char* tmp = std::getenv("TMPDIR");
  std::string base = tmp != nullptr && *tmp != '\0' ? tmp : "/tmp";
  // The semihosting command line has no quoting: the pipes' paths must not hold a space or a comma.
  if (base.find_first_of(" ,") != std::string::npos) base = "/tmp";
  std::vector<char> templ(base.begin(), base.end());
  const char suffix[] = "/flexarm-cycle-XXXXXX";
  templ.insert(templ.end(), suffix, suffix + sizeof suffix);
  if (::mkdtemp(templ.data()) == nullptr) {
    err = "--cycle-image: cannot create a directory in " + base + ": " + std::strerror(errno);
    return false;
  }
  dir_ = templ.data();
  samples_ = dir_ + "/samples.fifo";
  commands_ = dir_ + "/commands.fifo";
  console_ = dir_ + "/console.txt";
  if (::mkfifo(samples_.c_str(), 0600) != 0 || ::mkfifo(commands_.c_str(), 0600) != 0) {
    err = "--cycle-image: cannot create the named pipes in " + dir_ + ": " + std::strerror(errno);
    return false;
  }
  const std::string rate_arg = std::to_string(static_cast<long>(rate));
  const std::string semihosting =
      "enable=on,target=native,arg=flexarm_m7_pil,arg=" + samples_ + ",arg=" + commands_ + ",arg=" + rate_arg;
  std::vector<std::string> args = {qemu, "-M", kMachine, "-nographic", "-monitor", "none", "-serial", "none",
                                   "-icount", kIcount, "-semihosting-config", semihosting, "-kernel", image};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, console_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  const int spawned = ::posix_spawnp(&qemu_, qemu.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) {
    qemu_ = -1;
    err = "--cycle-image: cannot start " + qemu + ": " + std::strerror(spawned);
    return false;
  }
  // The image opens its input first: the write end opens once it reads (ENXIO until then).
  const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(kAnswerTimeoutS * 1e9);
  while ((out_fd_ = ::open(samples_.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC)) < 0) {
    if (errno != ENXIO || !qemu_alive() || monotonic_ns() > deadline) {
      fail("it did not open its input");
      err = failure_;
      return false;
    }
    sleep_ms(2);
  }
  ::fcntl(out_fd_, F_SETFL, ::fcntl(out_fd_, F_GETFL) & ~O_NONBLOCK);  // a record is written whole (< PIPE_BUF)
  in_fd_ = ::open(commands_.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (in_fd_ < 0) {
    err = "--cycle-image: cannot open " + commands_ + ": " + std::strerror(errno);
    return false;
  }
  rec::Word policy[rec::kPolicyWords];
  rec::encode_policy(safety_, policy);
  if (::write(out_fd_, policy, sizeof policy) != static_cast<ssize_t>(sizeof policy)) {
    fail("it did not take the policy record");
    err = failure_;
    return false;
  }
  rec::Word maneuver[rec::kManeuverWords];  // the run's trajectory (the circle: count 0)
  rec::encode_maneuver(params_.scenario.maneuver, maneuver);
  if (::write(out_fd_, maneuver, sizeof maneuver) != static_cast<ssize_t>(sizeof maneuver)) {
    fail("it did not take the maneuver record");
    err = failure_;
    return false;
  }
  std::uint64_t header[target::pil::kHeaderWords];
  if (!read_exact(header, sizeof header, "its header")) {
    err = failure_;
    return false;
  }
  char why[200] = "";
  if (header[0] != target::pil::kHeaderMagic)
    std::snprintf(why, sizeof why, "its header is not a PIL header (rebuild build/m7)");
  else if (header[3] != rec::kInputWords || header[4] != rec::kOutputWords)
    std::snprintf(why, sizeof why, "its records are %llu and %llu words, the host's %zu and %zu (rebuild build/m7)",
                  static_cast<unsigned long long>(header[3]), static_cast<unsigned long long>(header[4]),
                  rec::kInputWords, rec::kOutputWords);
  else if (header[1] != gain_design_hash_ || header[2] != avsc_design_hash(params_.avsc_design))
    std::snprintf(why, sizeof why,
                  "its AVSC gain's design %016llx (parameters' %016llx) is not the host's %016llx: the image flies "
                  "the gain compiled into it",
                  static_cast<unsigned long long>(header[1]), static_cast<unsigned long long>(header[2]),
                  static_cast<unsigned long long>(gain_design_hash_));
  if (why[0] != '\0') {
    err = std::string("--cycle-image ") + image + ": " + why;
    return false;
  }
  return true;
}

bool ImageCycle::read_exact(void* buf, std::size_t n, const char* what) {
  auto* p = static_cast<unsigned char*>(buf);
  std::size_t got = 0;
  const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(kAnswerTimeoutS * 1e9);
  char msg[160];
  while (got < n) {
    const std::int64_t left_ms = (deadline - monotonic_ns()) / 1000000;
    if (left_ms <= 0) {
      std::snprintf(msg, sizeof msg, "no %s within %g s", what, kAnswerTimeoutS);
      fail(msg);
      return false;
    }
    pollfd pfd{in_fd_, POLLIN, 0};
    if (::poll(&pfd, 1, static_cast<int>(left_ms)) < 0 && errno != EINTR) {
      fail("poll failed");
      return false;
    }
    const ssize_t r = ::read(in_fd_, p + got, n - got);
    if (r > 0) {
      got += static_cast<std::size_t>(r);
    } else if (r == 0 || (r < 0 && errno == EAGAIN)) {
      // No writer (yet: the image opens its output after its input, or any more: it ended).
      if (!qemu_alive()) {
        std::snprintf(msg, sizeof msg, "it ended before %s", what);
        fail(msg);
        return false;
      }
      if (r == 0) sleep_ms(1);
    } else if (errno != EINTR) {
      fail(std::strerror(errno));
      return false;
    }
  }
  return true;
}

bool ImageCycle::exchange(const rec::Word (&in)[rec::kInputWords]) {
  if (failed_) return false;
  ++stats_.operations;
  if (::write(out_fd_, in, sizeof in) != static_cast<ssize_t>(sizeof in)) {
    fail("it does not take input any more");
    return false;
  }
  rec::Word out[rec::kOutputWords];
  if (!read_exact(out, sizeof out, "answer")) return false;
  if (!rec::decode_output(out, rec_)) {
    fail("its answer is not an output record (core/cycle/cycle_records.hpp)");
    return false;
  }
  return true;
}

const CycleOutput& ImageCycle::run(rec::Op op, const CycleInput& in) {
  rec::Word w[rec::kInputWords];
  rec::encode_input(op, in, w);
  exchange(w);
  return rec_.output;
}

const CycleOutput& ImageCycle::step(const CycleInput& in) { return run(rec::Op::kStep, in); }

const CycleOutput& ImageCycle::restart(std::int64_t k) {
  CycleInput in;
  in.tick = k;
  return run(rec::Op::kRestart, in);
}

void ImageCycle::boot_safe() { run(rec::Op::kBootSafe, CycleInput{}); }

void ImageCycle::set_policy(std::int64_t hold_ticks, std::int64_t recover_ticks) {
  rec::Word w[rec::kInputWords];
  rec::encode_set_policy(hold_ticks, recover_ticks, w);
  exchange(w);
}

bool ImageCycle::finish(std::string& err) {
  if (failed_) {
    err = failure_;
    return false;
  }
  ::close(out_fd_);  // the end of its input: it writes its trailer and exits
  out_fd_ = -1;
  target::pil::Trailer t;
  if (!read_exact(&t, sizeof t, "trailer")) {
    err = failure_;
    return false;
  }
  const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(kAnswerTimeoutS * 1e9);
  while (qemu_alive() && monotonic_ns() < deadline) sleep_ms(2);
  if (qemu_ > 0) {
    fail("it did not exit after its input ended");
    err = failure_;
    return false;
  }
  if (t.magic != target::pil::kTrailerMagic || !WIFEXITED(status_) || WEXITSTATUS(status_) != 0) {
    fail(t.magic != target::pil::kTrailerMagic ? "its trailer is not a PIL trailer" : "it did not exit 0");
    err = failure_;
    return false;
  }
  stats_.steps = static_cast<std::int64_t>(t.steps);
  stats_.counts_total = static_cast<std::int64_t>(t.counts_total);
  stats_.counts_max = static_cast<std::int64_t>(t.counts_max);
  stats_.counts_min = static_cast<std::int64_t>(t.counts_min);
  stats_.overruns = static_cast<std::int64_t>(t.overruns);
  stats_.core_clock_hz = static_cast<std::int64_t>(t.core_clock_hz);
  stats_.stack_size = static_cast<std::int64_t>(t.stack_size);
  stats_.stack_used = static_cast<std::int64_t>(t.stack_used);
  stats_.step_stack = static_cast<std::int64_t>(t.step_stack);
  return true;
}

}  // namespace flexarm
