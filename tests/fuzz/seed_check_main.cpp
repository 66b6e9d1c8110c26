// Runs a harness (fuzz_target.hpp) once over committed inputs, without libFuzzer:
//   <harness>_seeds --accept DIR   every file in DIR must be accepted (the seed corpus: real
//                                  messages, configurations and command lines of today's code)
//   <harness>_seeds --replay DIR   every file in DIR must run without a crash (regression
//                                  inputs of bugs found by fuzzing; accepted or not)
// Exit 0 when all pass, 1 otherwise (each failing file named), 2 on bad usage or an empty DIR.

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_target.hpp"

int main(int argc, char** argv) {
  if (argc != 3 || (std::strcmp(argv[1], "--accept") != 0 && std::strcmp(argv[1], "--replay") != 0)) {
    std::fprintf(stderr, "usage: %s --accept|--replay DIR\n", argv[0]);
    return 2;
  }
  const bool must_accept = std::strcmp(argv[1], "--accept") == 0;
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(argv[2], ec))
    if (e.is_regular_file()) files.push_back(e.path());
  if (ec || files.empty()) {
    std::fprintf(stderr, "%s: no inputs in %s%s%s\n", argv[0], argv[2], ec ? ": " : "", ec ? ec.message().c_str() : "");
    return 2;
  }
  std::sort(files.begin(), files.end());
  int rejected = 0;
  for (const auto& path : files) {
    std::ifstream in(path, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const bool accepted =
        flexarm::fuzz::fuzz_one(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    if (must_accept && !accepted) {
      std::fprintf(stderr, "not accepted by today's code: %s\n", path.string().c_str());
      ++rejected;
    }
  }
  if (must_accept)
    std::printf("%s %s: %zu inputs, %d not accepted\n", argv[0], argv[2], files.size(), rejected);
  else
    std::printf("%s %s: %zu inputs replayed\n", argv[0], argv[2], files.size());
  if (rejected > 0)
    std::fprintf(stderr,
                 "the seed corpus no longer matches the message formats: regenerate it with "
                 "tests/fuzz/make_corpus.py (docs/fuzzing.md)\n");
  return rejected == 0 ? 0 : 1;
}
