#pragma once
// Reproducible elementary functions of the controller core (docs/determinism.md): the same bits on
// every target.
//
// The controller step's commands must be the same bits on every IEEE-754 double machine (the
// host's glibc build, the Cortex-M7's newlib build), so the core does not call libm: these
// functions use only IEEE double + - * / and integer operations, never FMA (the core is built
// with -ffp-contract=off), constant tables, no heap, no exceptions. Each is within 1 ulp of the exact value over its domain, measured against a
// 200-bit reference (tests/py/test_reproducible_math.py).

namespace flexarm::reproducible {

// |x| up to kTrigMax: Cody-Waite reduction by pi/2 in four parts (33 + 33 + 33 + 53 bits of
// pi/2), exact for every double of the domain; beyond it (and for infinities, NaN) NaN.
constexpr double kTrigMax = 0x1.921fb5p+20;  // just below 2^20 pi/2 ~ 1.647e6

struct SinCos {
  double s, c;
};

double sin(double x);
double cos(double x);
// sin(x) and cos(x) with one range reduction: the same bits as sin(x), cos(x).
SinCos sincos(double x);

// x^r for x >= 0 (x = 0: 0 for r > 0, +inf for r < 0), as exp(r ln x) with ln x and r ln x in
// double-double; r finite, |r| < 2^900. x < 0 or NaN: NaN.
double pow_pos(double x, double r);

}  // namespace flexarm::reproducible
