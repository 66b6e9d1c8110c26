#include "platform/command_line.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace flexarm {

void CommandLine::text(const std::string& flag, std::string* dst, const std::string& what) {
  options_.push_back({flag, true, [dst](const std::string& v) { return *dst = v, true; }, flag + " needs " + what});
}

void CommandLine::choice(const std::string& flag, std::string* dst, const std::vector<std::string>& allowed) {
  std::string list;
  for (std::size_t i = 0; i < allowed.size(); ++i)
    list += (i == 0 ? "" : (i + 1 == allowed.size() ? " or " : ", ")) + allowed[i];
  options_.push_back({flag, true,
                      [dst, allowed](const std::string& v) {
                        for (const std::string& a : allowed)
                          if (v == a) return *dst = v, true;
                        return false;
                      },
                      flag + ": " + list});
}

void CommandLine::number(const std::string& flag, double* dst, double lo, double hi, const std::string& what) {
  options_.push_back({flag, true,
                      [dst, lo, hi](const std::string& v) {
                        char* end = nullptr;
                        const double x = std::strtod(v.c_str(), &end);
                        if (v.empty() || *end != '\0' || !std::isfinite(x) || !(x > lo) || x > hi) return false;
                        *dst = x;
                        return true;
                      },
                      flag + " needs " + what});
}

void CommandLine::integer(const std::string& flag, int* dst, int lo, int hi, const std::string& what) {
  options_.push_back({flag, true,
                      [dst, lo, hi](const std::string& v) {
                        char* end = nullptr;
                        errno = 0;
                        const long x = std::strtol(v.c_str(), &end, 10);
                        if (v.empty() || *end != '\0' || errno != 0 || x < lo || x > hi) return false;
                        *dst = static_cast<int>(x);
                        return true;
                      },
                      flag + " needs " + what});
}

void CommandLine::integer(const std::string& flag, long long* dst, long long lo, long long hi, const std::string& what) {
  options_.push_back({flag, true,
                      [dst, lo, hi](const std::string& v) {
                        char* end = nullptr;
                        errno = 0;
                        const long long x = std::strtoll(v.c_str(), &end, 10);
                        if (v.empty() || *end != '\0' || errno != 0 || x < lo || x > hi) return false;
                        *dst = x;
                        return true;
                      },
                      flag + " needs " + what});
}

void CommandLine::toggle(const std::string& flag, bool* dst) {
  options_.push_back({flag, false, [dst](const std::string&) { return *dst = true, true; }, ""});
}

void CommandLine::custom(const std::string& flag, std::function<bool(const std::string&)> parse,
                         const std::string& what) {
  options_.push_back({flag, true, std::move(parse), flag + " needs " + what});
}

void CommandLine::positional(std::vector<std::string>* dst, std::size_t max_count, const std::string& what) {
  positional_ = dst;
  max_positional_ = max_count;
  positional_what_ = what;
}

CommandLine::Result CommandLine::parse(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") return Result::kHelp;
    if (positional_ != nullptr && !a.empty() && a[0] != '-') {
      if (positional_->size() == max_positional_) {
        error_ = "at most " + std::to_string(max_positional_) + " " + positional_what_ + " (got '" + a + "' too)";
        return Result::kError;
      }
      positional_->push_back(a);
      continue;
    }
    const Option* opt = nullptr;
    for (const Option& o : options_)
      if (o.flag == a) opt = &o;
    if (opt == nullptr) {
      error_ = "unknown argument '" + a + "'";
      return Result::kError;
    }
    if (!opt->takes_value) {
      opt->apply("");
      continue;
    }
    if (i + 1 >= argc || !opt->apply(argv[++i])) {
      error_ = opt->message;
      return Result::kError;
    }
  }
  return Result::kOk;
}

int CommandLine::parse_for_main(int argc, char** argv, void (*usage)(std::FILE*), int (*fail)(const std::string&)) {
  switch (parse(argc, argv)) {
    case Result::kHelp: usage(stdout); return 0;
    case Result::kError: usage(stderr); return fail(error_);
    case Result::kOk: break;
  }
  return -1;
}

}  // namespace flexarm
