"""The core's deterministic elementary functions (firmware/core/math/reproducible_math.*,
docs/determinism.md) against a 200-bit reference (mpmath): at most 1 ulp everywhere on their
domains, for random arguments over the domain and the hard cases (multiples of pi/2, tiny,
subnormal, the domain's ends, the controller step's own arguments and exponents).

tests/cpp/reproducible_math_dump evaluates the functions: lines of hex bit patterns in, out.
"""

from __future__ import annotations

import json
import math
import random
import re
import struct
import subprocess
from fractions import Fraction

import mpmath
import pytest

from support.paths import BUILD_DIR, REPO
DUMP = BUILD_DIR / "tests" / "cpp" / "reproducible_math_dump"
SOURCE = REPO / "firmware" / "core" / "math" / "reproducible_math.cpp"

mpmath.mp.prec = 200
TRIG_MAX = float.fromhex("0x1.921fb5p+20")  # reproducible::kTrigMax
PIO2 = mpmath.pi / 2
OVERFLOW = mpmath.ldexp(2**54 - 1, 1024 - 54)  # from here on, a result rounds to +inf


def bits(x: float) -> str:
    return f"{struct.unpack('<Q', struct.pack('<d', x))[0]:016x}"


def unbits(h: str) -> float:
    return float(struct.unpack("<d", struct.pack("<Q", int(h, 16)))[0])


def run_dump(lines: list[str]) -> list[list[float]]:
    r = subprocess.run([str(DUMP)], input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    out = [[unbits(w) for w in line.split()] for line in r.stdout.splitlines()]
    assert len(out) == len(lines)
    return out


def ulp_of(v: mpmath.mpf) -> mpmath.mpf:
    """The ulp of the double binade holding the exact value v (subnormal spacing below 2^-1022)."""
    if v == 0:
        return mpmath.ldexp(1, -1074)
    e = int(mpmath.floor(mpmath.log(abs(v), 2)))
    if mpmath.ldexp(1, e) > abs(v):  # log2 rounded up across a power of two
        e -= 1
    return mpmath.ldexp(1, max(e, -1022) - 52)


def ulp_error(got: float, exact: mpmath.mpf) -> float:
    return float(abs(mpmath.mpf(got) - exact) / ulp_of(exact))


def measure(name: str, got: list[float], exact: list[mpmath.mpf]) -> tuple[float, float]:
    errors = [ulp_error(g, e) for g, e in zip(got, exact)]
    rounded = sum(g == float(e) for g, e in zip(got, exact)) / len(got)
    worst = max(range(len(errors)), key=errors.__getitem__)
    print(f"{name}: {len(got)} arguments, max {errors[worst]:.3f} ulp (argument {worst}), "
          f"correctly rounded {100 * rounded:.2f} %")
    return errors[worst], rounded


def nearest_to_multiples_of_pio2(rng: random.Random, n: int) -> list[float]:
    """The doubles nearest to k pi/2 and their neighbours: the reduction's hardest cases."""
    ks = list(range(1, 200)) + [rng.randrange(1, 2**20) for _ in range(n)]
    xs = []
    for k in ks:
        x = float(k * PIO2)
        if abs(x) <= TRIG_MAX:
            xs += [x, math.nextafter(x, 0.0), math.nextafter(x, math.inf)]
    return xs


def trig_arguments() -> list[float]:
    rng = random.Random(20260101)
    xs = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 2.0**-27, math.nextafter(2.0**-27, 0.0),
          2.0**-26, 1e-10, 0.5, 1.0, 2.0, float(mpmath.pi / 4), math.nextafter(float(mpmath.pi / 4), 0.0),
          math.nextafter(float(mpmath.pi / 4), 4.0), TRIG_MAX, -TRIG_MAX, 1e6, -1e6, 1e5]
    xs += [rng.uniform(-TRIG_MAX, TRIG_MAX) for _ in range(2000)]
    xs += [rng.choice((-1, 1)) * 2.0 ** rng.uniform(-40, 20.6) for _ in range(2000)]
    xs += [rng.uniform(-4.0, 4.0) for _ in range(2000)]  # the arm's absolute angles
    xs += [2.0 * rng.uniform(0.0, 1e5) for _ in range(1000)]  # w t, w = 2 rad/s, t <= 1e5 s
    xs += [2.0 * k * 1e-3 for k in range(0, 100_000_000, 97_001)]  # w t at the 1 kHz ticks
    xs += nearest_to_multiples_of_pio2(rng, 1500)
    return xs


@pytest.fixture(scope="module")
def trig() -> tuple[list[float], list[list[float]], list[list[float]], list[list[float]]]:
    xs = trig_arguments()
    return (xs, run_dump([f"sin {bits(x)}" for x in xs]), run_dump([f"cos {bits(x)}" for x in xs]),
            run_dump([f"sincos {bits(x)}" for x in xs]))


def test_sin_within_one_ulp(trig) -> None:  # type: ignore[no-untyped-def]
    xs, s, _, _ = trig
    worst, rounded = measure("sin", [v[0] for v in s], [mpmath.sin(mpmath.mpf(x)) for x in xs])
    assert worst <= 1.0
    assert rounded >= 0.99


def test_cos_within_one_ulp(trig) -> None:  # type: ignore[no-untyped-def]
    xs, _, c, _ = trig
    worst, rounded = measure("cos", [v[0] for v in c], [mpmath.cos(mpmath.mpf(x)) for x in xs])
    assert worst <= 1.0
    assert rounded >= 0.99


def test_sincos_is_sin_and_cos_bit_for_bit(trig) -> None:  # type: ignore[no-untyped-def]
    xs, s, c, sc = trig
    assert all(bits(a[0]) == bits(b[0]) and bits(a[1]) == bits(d[0]) for a, b, d in zip(sc, s, c))


def test_sin_keeps_the_sign_of_zero_and_tiny_arguments() -> None:
    out = run_dump([f"sin {bits(x)}" for x in (-0.0, -5e-324, 1e-300)])
    assert [bits(v[0]) for v in out] == [bits(-0.0), bits(-5e-324), bits(1e-300)]


def test_trig_outside_the_domain_is_nan() -> None:
    xs = [math.nextafter(TRIG_MAX, math.inf), -2e6, 1e300, math.inf, -math.inf, math.nan]
    for op in ("sin", "cos", "sincos"):
        assert all(math.isnan(v) for row in run_dump([f"{op} {bits(x)}" for x in xs]) for v in row), op


def terminal_law_exponents() -> list[float]:
    """r = p/q and 1 - r for every p, q the configuration accepts (odd, q < p < 2q, <= 99),
    computed as the law computes them."""
    rs = []
    for q in range(1, 100, 2):
        for p in range(q + 2, min(2 * q, 100), 2):
            r = p / q
            rs += [r, 1.0 - r]
    return rs


def pow_arguments() -> list[tuple[float, float]]:
    rng = random.Random(20260102)
    paper = [5 / 3, 1.0 - 5 / 3]
    xs = [0.0, 5e-324, 1e-310, 2.2250738585072014e-308, 1e-300, 1e-4, 0.5, 1.0, math.nextafter(1.0, 0.0),
          math.nextafter(1.0, 2.0), 2.0, 3.0, 10.0, 1e6, 4.0, 0.25, 1.0 + 2.0**-30, 1.0 - 2.0**-30]
    args = [(x, r) for x in xs for r in paper + [0.5, 1.0, 1.5, 2.0, 1e-3, -1.0, 0.999]]
    for r in paper:
        args += [(rng.uniform(0.0, 1e6), r) for _ in range(1000)]
        args += [(2.0 ** rng.uniform(-1074, 20), r) for _ in range(1000)]
        args += [(1e-4 + rng.uniform(0.0, 2.0), r) for _ in range(1000)]  # the law's |e_dot| + eps
        args += [(1.0 + rng.uniform(-1e-6, 1e-6), r) for _ in range(300)]
    args += [(2.0 ** rng.uniform(-40, 20), r) for r in terminal_law_exponents() for _ in range(4)]
    args += [(2.0 ** rng.uniform(-1074, 20), rng.uniform(0.0, 2.0)) for _ in range(2000)]
    args += [(rng.uniform(0.0, 1e6), rng.uniform(-1.0, 2.0)) for _ in range(2000)]
    return args


def test_pow_within_one_ulp() -> None:
    args = pow_arguments()
    got = [v[0] for v in run_dump([f"pow {bits(x)} {bits(r)}" for x, r in args])]
    assert all(g == (0.0 if r > 0 else math.inf) for g, (x, r) in zip(got, args) if x == 0.0)
    got, args = [g for g, (x, _) in zip(got, args) if x > 0], [a for a in args if a[0] > 0]
    exact = [mpmath.power(mpmath.mpf(x), mpmath.mpf(r)) for x, r in args]
    overflow = [e >= OVERFLOW for e in exact]
    assert all(g == math.inf for g, o in zip(got, overflow) if o)
    got, exact = [g for g, o in zip(got, overflow) if not o], [e for e, o in zip(exact, overflow) if not o]
    worst, rounded = measure("pow_pos", got, exact)
    assert worst <= 1.0
    assert rounded >= 0.99


def test_pow_special_values() -> None:
    cases = [((0.0, -2 / 3), math.inf), ((math.inf, 5 / 3), math.inf), ((math.inf, -2 / 3), 0.0),
             ((7.0, 0.0), 1.0), ((1.0, 5 / 3), 1.0), ((1e300, 2.0), math.inf), ((1e-300, 2.0), 0.0)]
    got = run_dump([f"pow {bits(x)} {bits(r)}" for (x, r), _ in cases])
    assert [v[0] for v in got] == [want for _, want in cases]
    nans = run_dump([f"pow {bits(x)} {bits(r)}" for x, r in ((-1.0, 0.5), (math.nan, 0.5), (2.0, math.nan))])
    assert all(math.isnan(v[0]) for v in nans)


def constant(name: str) -> float:
    m = re.search(rf"\b{name} = (-?0x[0-9a-fp.+-]+);", SOURCE.read_text())
    assert m, name
    return float.fromhex(m.group(1))


def table(name: str) -> list[tuple[float, float]]:
    body = re.search(rf"{name}\[64\] = \{{(.*?)\n\}};", SOURCE.read_text(), re.S)
    assert body, name
    rows = re.findall(r"\{(-?0x[0-9a-fp.+-]+), (-?0x[0-9a-fp.+-]+)\}", body.group(1))
    return [(float.fromhex(a), float.fromhex(b)) for a, b in rows]


def significant_bits(x: float) -> int:
    m = Fraction(abs(x))
    while m.denominator != 1:
        m *= 2
    n = m.numerator
    while n % 2 == 0:
        n //= 2
    return n.bit_length()


def rounded_pair(v: mpmath.mpf) -> tuple[float, float]:
    hi = float(v)
    return hi, float(v - hi)


def test_the_tables_are_the_rounded_exact_values() -> None:
    assert table("kLogTable") == [rounded_pair(mpmath.log(1 + mpmath.mpf(j) / 64)) for j in range(64)]
    assert table("kExp2Table") == [rounded_pair(mpmath.power(2, mpmath.mpf(j) / 64)) for j in range(64)]


def test_the_split_constants_sum_to_their_value_and_multiply_exactly() -> None:
    p = [constant(f"kP{i}") for i in (1, 2, 3, 4)]
    assert abs(sum(mpmath.mpf(v) for v in p) - PIO2) < mpmath.ldexp(1, -155)
    assert [significant_bits(v) <= 33 for v in p[:3]] == [True] * 3  # k p_i exact for k <= 2^20
    ln2 = mpmath.log(2)
    assert abs(mpmath.mpf(constant("kLn2Hi")) + constant("kLn2Lo") - ln2) < mpmath.ldexp(1, -98)
    assert significant_bits(constant("kLn2Hi")) <= 42  # e ln2_hi exact for |e| <= 1200
    assert abs(mpmath.mpf(constant("kE1")) + constant("kE2") - ln2 / 64) < mpmath.ldexp(1, -97)
    assert significant_bits(constant("kE1")) <= 36  # k ln2/64_hi exact for |k| <= 2^17
    assert constant("kTwoOverPi") == float(2 / mpmath.pi) and constant("k64OverLn2") == float(64 / ln2)


def test_every_target_compiles_without_contraction_or_fast_math() -> None:
    """The same arithmetic on every target: -ffp-contract=off -fno-fast-math in every compile
    command of the build (CMakeLists.txt FLEXARM_FP_FLAGS), no -march, no -ffast-math."""
    commands = json.loads((BUILD_DIR / "compile_commands.json").read_text())
    assert any(c["file"].endswith("core/math/reproducible_math.cpp") for c in commands)
    for c in commands:
        flags = c["command"].split()
        assert "-ffp-contract=off" in flags and "-fno-fast-math" in flags, c["file"]
        assert not any(f == "-ffast-math" or f.startswith("-march") for f in flags), c["file"]
