#pragma once
// The command line of the C++ programs (init time only; may allocate): options are declared
// with where their value goes and how it is checked, then parse() reads argv in one pass and
// gives the first error as one sentence ("--duration needs a positive number of seconds",
// "--clock: lockstep or realtime", "unknown argument '--x'").

#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace flexarm {

class CommandLine {
 public:
  enum class Result { kOk, kHelp, kError };

  // --flag VALUE; what: the value's description, e.g. "a file".
  void text(const std::string& flag, std::string* dst, const std::string& what);
  // --flag VALUE, one of allowed.
  void choice(const std::string& flag, std::string* dst, const std::vector<std::string>& allowed);
  // --flag NUMBER with lo < NUMBER <= hi (finite).
  void number(const std::string& flag, double* dst, double lo, double hi, const std::string& what);
  // --flag INTEGER with lo <= INTEGER <= hi.
  void integer(const std::string& flag, int* dst, int lo, int hi, const std::string& what);
  void integer(const std::string& flag, long long* dst, long long lo, long long hi, const std::string& what);
  // --flag alone sets *dst.
  void toggle(const std::string& flag, bool* dst);
  // --flag VALUE parsed by parse (false: "<flag> needs <what>").
  void custom(const std::string& flag, std::function<bool(const std::string&)> parse, const std::string& what);
  // Arguments without a leading '-', at most max_count of them (what names them in errors).
  void positional(std::vector<std::string>* dst, std::size_t max_count, const std::string& what);

  // -h / --help give kHelp. On kError, error() says why.
  Result parse(int argc, char** argv);
  const std::string& error() const { return error_; }
  // parse() as the programs' mains use it: -1 to go on; --help: usage(stdout), 0; an error:
  // usage(stderr), then fail(error()), which prints it and gives the exit code.
  int parse_for_main(int argc, char** argv, void (*usage)(std::FILE*), int (*fail)(const std::string&));

 private:
  struct Option {
    std::string flag;
    bool takes_value;
    std::function<bool(const std::string&)> apply;  // false: the value is invalid
    std::string message;                            // the error for a missing or invalid value
  };
  std::vector<Option> options_;
  std::vector<std::string>* positional_ = nullptr;
  std::size_t max_positional_ = 0;
  std::string positional_what_;
  std::string error_;
};

}  // namespace flexarm
