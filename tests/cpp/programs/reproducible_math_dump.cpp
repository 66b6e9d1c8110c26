// The C++ end of tests/py/test_reproducible_math.py: reads lines "sin X", "cos X", "sincos X" or
// "pow X R" (X, R: IEEE-754 bit patterns in hex) from stdin and prints each result's bit
// pattern in hex, one line per input line ("sincos": sin and cos).

#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include "core/math/reproducible_math.hpp"

namespace {

double from_bits(std::uint64_t b) {
  double x;
  std::memcpy(&x, &b, sizeof x);
  return x;
}

std::uint64_t bits_of(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

}  // namespace

int main() {
  char op[16];
  std::uint64_t a = 0, b = 0;
  while (std::scanf("%15s %" SCNx64, op, &a) == 2) {
    const double x = from_bits(a);
    if (std::strcmp(op, "sin") == 0) {
      std::printf("%016" PRIx64 "\n", bits_of(flexarm::reproducible::sin(x)));
    } else if (std::strcmp(op, "cos") == 0) {
      std::printf("%016" PRIx64 "\n", bits_of(flexarm::reproducible::cos(x)));
    } else if (std::strcmp(op, "sincos") == 0) {
      const flexarm::reproducible::SinCos sc = flexarm::reproducible::sincos(x);
      std::printf("%016" PRIx64 " %016" PRIx64 "\n", bits_of(sc.s), bits_of(sc.c));
    } else if (std::strcmp(op, "pow") == 0 && std::scanf("%" SCNx64, &b) == 1) {
      std::printf("%016" PRIx64 "\n", bits_of(flexarm::reproducible::pow_pos(x, from_bits(b))));
    } else {
      std::fprintf(stderr, "reproducible_math_dump: bad line at '%s'\n", op);
      return 2;
    }
  }
  return 0;
}
