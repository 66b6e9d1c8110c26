#include "core/math/reproducible_math.hpp"

#include <cstdint>
#include <cstring>
#include <limits>

namespace flexarm::reproducible {
namespace {

// ---- exact building blocks (Knuth's two-sum, Dekker's product): IEEE + - * only ----------

// s + e == a + b exactly.
inline void two_sum(double a, double b, double& s, double& e) {
  s = a + b;
  const double bb = s - a;
  e = (a - (s - bb)) + (b - bb);
}

// a = hi + lo, each of at most 26 significant bits (Veltkamp); |a| < 2^995.
inline void split(double a, double& hi, double& lo) {
  const double c = 134217729.0 * a;  // 2^27 + 1
  hi = c - (c - a);
  lo = a - hi;
}

// p + e == a * b exactly (no underflow, no overflow).
inline void two_prod(double a, double b, double& p, double& e) {
  p = a * b;
  double ah, al, bh, bl;
  split(a, ah, al);
  split(b, bh, bl);
  e = ((ah * bh - p) + ah * bl + al * bh) + al * bl;
}

inline double abs_of(double x) { return x < 0.0 ? -x : x; }

// Round to the nearest integer (ties to even) for |x| < 2^51, as a double.
constexpr double kRoundShift = 0x1.8p52;
inline double nearest_int(double x) { return (x + kRoundShift) - kRoundShift; }

inline std::uint64_t bits_of(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

inline double from_bits(std::uint64_t b) {
  double x;
  std::memcpy(&x, &b, sizeof x);
  return x;
}

// 2^n for a normal exponent, -1022 <= n <= 1023.
inline double pow2(int n) { return from_bits(static_cast<std::uint64_t>(n + 1023) << 52); }

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// ---- sin, cos --------------------------------------------------------------------------

constexpr double kPio4 = 0x1.921fb54442d18p-1;
constexpr double kTwoOverPi = 0x1.45f306dc9c883p-1;
// pi/2 = kP1 + kP2 + kP3 + kP4 + O(2^-157): kP1, kP2 of 33 significant bits, kP3 of 29,
// so k * kP1, k * kP2, k * kP3 are exact for |k| <= 2^20.
constexpr double kP1 = 0x1.921fb54400000p+0;
constexpr double kP2 = 0x1.0b4611a600000p-34;
constexpr double kP3 = 0x1.3198a2e000000p-69;
constexpr double kP4 = 0x1.b839a252049c1p-104;
constexpr double kTiny = 0x1p-27;  // below it sin x rounds to x and cos x to 1

// x = q pi/2 + (hi + lo), |hi| <= pi/4 (1 + 2^-30), |lo| <= ulp(hi), for |x| <= kTrigMax.
struct Reduced {
  double hi, lo;
  int quadrant;  // q mod 4
};

Reduced reduce(double x) {
  if (abs_of(x) <= kPio4) return {x, 0.0, 0};
  const double k = nearest_int(x * kTwoOverPi);
  const double t = x - k * kP1;  // exact: t and k kP1 are within a factor 2 (Sterbenz)
  double s1, e1, s2, e2, hi, lo;
  two_sum(t, -(k * kP2), s1, e1);
  two_sum(s1, -(k * kP3), s2, e2);
  two_sum(s2, (e1 + e2) - k * kP4, hi, lo);
  return {hi, lo, static_cast<int>(k) & 3};
}

// Taylor coefficients (the series' remainders on |r| <= pi/4 are below 2^-62 relative).
constexpr double kS5 = 1.0 / 120.0, kS7 = -1.0 / 5040.0, kS9 = 1.0 / 362880.0, kS11 = -1.0 / 39916800.0,
                 kS13 = 1.0 / 6227020800.0, kS15 = -1.0 / 1307674368000.0, kS17 = 1.0 / 355687428096000.0,
                 kS19 = -1.0 / 121645100408832000.0;
constexpr double kC4 = 1.0 / 24.0, kC6 = -1.0 / 720.0, kC8 = 1.0 / 40320.0, kC10 = -1.0 / 3628800.0,
                 kC12 = 1.0 / 479001600.0, kC14 = -1.0 / 87178291200.0, kC16 = 1.0 / 20922789888000.0,
                 kC18 = -1.0 / 6402373705728000.0;

// sin(hi + lo) = hi - hi^3/6 + hi^5 S(hi^2) + lo (1 - hi^2/2): hi - hi^3/6 in double-double,
// the rest (at most 2.5e-3 hi) in double, one rounding at the end.
double sin_kernel(double hi, double lo) {
  double zh, zl, ch, cl, ph, pl, s, e;
  two_prod(hi, hi, zh, zl);
  two_prod(zh, hi, ch, cl);  // hi^3 = ch + cl
  cl += zl * hi;
  const double qh = ch / 6.0;
  two_prod(qh, 6.0, ph, pl);
  const double ql = (((ch - ph) - pl) + cl) / 6.0;  // hi^3 / 6 = qh + ql
  const double z = zh;
  const double poly = kS5 + z * (kS7 + z * (kS9 + z * (kS11 + z * (kS13 + z * (kS15 + z * (kS17 + z * kS19))))));
  two_sum(hi, -qh, s, e);
  return s + (e + ((lo - ql) + ((ch * z) * poly - (0.5 * z) * lo)));
}

// cos(hi + lo) = 1 - hi^2/2 + hi^4 C(hi^2) - hi lo: 1 - hi^2/2 in double-double.
double cos_kernel(double hi, double lo) {
  double zh, zl, w, ew;
  two_prod(hi, hi, zh, zl);
  two_sum(1.0, -0.5 * zh, w, ew);
  const double z = zh;
  const double poly = kC4 + z * (kC6 + z * (kC8 + z * (kC10 + z * (kC12 + z * (kC14 + z * (kC16 + z * kC18))))));
  return w + (ew + (((z * z) * poly - 0.5 * zl) - hi * lo));
}

// ---- pow_pos: exp(r ln x) ----------------------------------------------------------------

// ln 2 = kLn2Hi + kLn2Lo, kLn2Hi of 42 bits: e kLn2Hi exact for |e| <= 1200.
constexpr double kLn2Hi = 0x1.62e42fefa3800p-1;
constexpr double kLn2Lo = 0x1.ef35793c76730p-45;
// ln 2 / 64 = kE1 + kE2, kE1 of 36 bits: k kE1 exact for |k| <= 2^17.
constexpr double kE1 = 0x1.62e42fefa0000p-7;
constexpr double kE2 = 0x1.cf79abc9e3b3ap-46;
constexpr double k64OverLn2 = 0x1.71547652b82fep+6;

struct DoubleDouble {
  double hi, lo;
};

// ln(1 + j/64) = hi + lo (hi = RN(ln(1 + j/64)), lo = RN(ln(1 + j/64) - hi)).
constexpr DoubleDouble kLogTable[64] = {
    {0x0.0p+0, 0x0.0p+0},
    {0x1.fc0a8b0fc03e4p-7, -0x1.83092c59642a1p-62},
    {0x1.f829b0e783300p-6, 0x1.33e3f04f1ef23p-60},
    {0x1.77458f632dcfcp-5, 0x1.18d3ca87b9296p-59},
    {0x1.f0a30c01162a6p-5, 0x1.85f325c5bbacdp-59},
    {0x1.341d7961bd1d1p-4, -0x1.b599f227becbbp-58},
    {0x1.6f0d28ae56b4cp-4, -0x1.906d99184b992p-58},
    {0x1.a926d3a4ad563p-4, 0x1.942f48aa70ea9p-58},
    {0x1.e27076e2af2e6p-4, -0x1.61578001e0162p-60},
    {0x1.0d77e7cd08e59p-3, 0x1.9a5dc5e9030acp-57},
    {0x1.29552f81ff523p-3, 0x1.301771c407dbfp-57},
    {0x1.44d2b6ccb7d1ep-3, 0x1.9f4f6543e1f88p-57},
    {0x1.5ff3070a793d4p-3, -0x1.bc60efafc6f6ep-58},
    {0x1.7ab890210d909p-3, 0x1.be36b2d6a0608p-59},
    {0x1.9525a9cf456b4p-3, 0x1.d904c1d4e2e26p-57},
    {0x1.af3c94e80bff3p-3, -0x1.398cff3641985p-58},
    {0x1.c8ff7c79a9a22p-3, -0x1.4f689f8434012p-57},
    {0x1.e27076e2af2e6p-3, -0x1.61578001e0162p-59},
    {0x1.fb9186d5e3e2bp-3, -0x1.caaae64f21acbp-57},
    {0x1.0a324e27390e3p-2, 0x1.7dcfde8061c03p-56},
    {0x1.1675cababa60ep-2, 0x1.ce63eab883717p-61},
    {0x1.22941fbcf7966p-2, -0x1.76f5eb09628afp-56},
    {0x1.2e8e2bae11d31p-2, -0x1.8f4cdb95ebdf9p-56},
    {0x1.3a64c556945eap-2, -0x1.c68651945f97cp-57},
    {0x1.4618bc21c5ec2p-2, 0x1.f42decdeccf1dp-56},
    {0x1.51aad872df82dp-2, 0x1.3927ac19f55e3p-59},
    {0x1.5d1bdbf5809cap-2, 0x1.4236383dc7fe1p-56},
    {0x1.686c81e9b14afp-2, -0x1.ddea0f7f58e3dp-57},
    {0x1.739d7f6bbd007p-2, -0x1.8c76ceb014b04p-56},
    {0x1.7eaf83b82afc3p-2, 0x1.92ce979ed2950p-56},
    {0x1.89a3386c1425bp-2, -0x1.29639dfbbf0fbp-56},
    {0x1.947941c2116fbp-2, -0x1.16cc8bae0bbe4p-56},
    {0x1.9f323ecbf984cp-2, -0x1.a92e513217f5cp-59},
    {0x1.a9cec9a9a084ap-2, -0x1.cadec02b436afp-56},
    {0x1.b44f77bcc8f63p-2, -0x1.cd04495459c78p-56},
    {0x1.beb4d9da71b7cp-2, -0x1.0f3c590a887cap-59},
    {0x1.c8ff7c79a9a22p-2, -0x1.4f689f8434012p-56},
    {0x1.d32fe7e00ebd5p-2, 0x1.877b232fafa37p-56},
    {0x1.dd46a04c1c4a1p-2, -0x1.0467656d8b892p-56},
    {0x1.e744261d68788p-2, -0x1.c825c90c344b9p-58},
    {0x1.f128f5faf06edp-2, -0x1.328df13bb38c3p-56},
    {0x1.faf588f78f31fp-2, -0x1.328260d8abca0p-57},
    {0x1.02552a5a5d0ffp-1, -0x1.cb1cb51408c00p-56},
    {0x1.0723e5c1cdf40p-1, 0x1.395e58e2445bbp-55},
    {0x1.0be72e4252a83p-1, -0x1.259da11330801p-55},
    {0x1.109f39e2d4c97p-1, -0x1.0e09b27a4373ap-60},
    {0x1.154c3d2f4d5eap-1, -0x1.59c33171a6876p-55},
    {0x1.19ee6b467c96fp-1, -0x1.9d1a11443f10cp-56},
    {0x1.1e85f5e7040d0p-1, 0x1.ef62cd2f9f1e3p-56},
    {0x1.23130d7bebf43p-1, -0x1.f48725e374d6ep-55},
    {0x1.2795e1289b11bp-1, -0x1.487c0c246978ep-57},
    {0x1.2c0e9ed448e8cp-1, -0x1.1a158f3917586p-55},
    {0x1.307d7334f10bep-1, 0x1.fb590a1f566dap-57},
    {0x1.34e289d9ce1d3p-1, 0x1.6eb92d885ce4fp-57},
    {0x1.393e0d3562a1ap-1, -0x1.58eef67f2483ap-55},
    {0x1.3d9026a7156fbp-1, -0x1.6fef670bd4b62p-55},
    {0x1.41d8fe84672aep-1, 0x1.9192f30bd1806p-55},
    {0x1.4618bc21c5ec2p-1, 0x1.f42decdeccf1dp-55},
    {0x1.4a4f85db03ebbp-1, 0x1.13dfa3d3761b6p-60},
    {0x1.4e7d811b75bb1p-1, -0x1.8d3d9ea6e9ea9p-55},
    {0x1.52a2d265bc5abp-1, -0x1.1883750ea4d0ap-57},
    {0x1.56bf9d5b3f399p-1, 0x1.0471885cd8ff3p-55},
    {0x1.5ad404c359f2dp-1, -0x1.35955683f7196p-59},
    {0x1.5ee02a9241675p-1, 0x1.c358257f49082p-55},
};

// 2^(j/64) = hi + lo, rounded the same way.
constexpr DoubleDouble kExp2Table[64] = {
    {0x1.0000000000000p+0, 0x0.0p+0},
    {0x1.02c9a3e778061p+0, -0x1.19083535b085dp-56},
    {0x1.059b0d3158574p+0, 0x1.d73e2a475b465p-55},
    {0x1.0874518759bc8p+0, 0x1.186be4bb284ffp-57},
    {0x1.0b5586cf9890fp+0, 0x1.8a62e4adc610bp-54},
    {0x1.0e3ec32d3d1a2p+0, 0x1.03a1727c57b53p-59},
    {0x1.11301d0125b51p+0, -0x1.6c51039449b3ap-54},
    {0x1.1429aaea92de0p+0, -0x1.32fbf9af1369ep-54},
    {0x1.172b83c7d517bp+0, -0x1.19041b9d78a76p-55},
    {0x1.1a35beb6fcb75p+0, 0x1.e5b4c7b4968e4p-55},
    {0x1.1d4873168b9aap+0, 0x1.e016e00a2643cp-54},
    {0x1.2063b88628cd6p+0, 0x1.dc775814a8495p-55},
    {0x1.2387a6e756238p+0, 0x1.9b07eb6c70573p-54},
    {0x1.26b4565e27cddp+0, 0x1.2bd339940e9d9p-55},
    {0x1.29e9df51fdee1p+0, 0x1.612e8afad1255p-55},
    {0x1.2d285a6e4030bp+0, 0x1.0024754db41d5p-54},
    {0x1.306fe0a31b715p+0, 0x1.6f46ad23182e4p-55},
    {0x1.33c08b26416ffp+0, 0x1.32721843659a6p-54},
    {0x1.371a7373aa9cbp+0, -0x1.63aeabf42eae2p-54},
    {0x1.3a7db34e59ff7p+0, -0x1.5e436d661f5e3p-56},
    {0x1.3dea64c123422p+0, 0x1.ada0911f09ebcp-55},
    {0x1.4160a21f72e2ap+0, -0x1.ef3691c309278p-58},
    {0x1.44e086061892dp+0, 0x1.89b7a04ef80d0p-59},
    {0x1.486a2b5c13cd0p+0, 0x1.3c1a3b69062f0p-56},
    {0x1.4bfdad5362a27p+0, 0x1.d4397afec42e2p-56},
    {0x1.4f9b2769d2ca7p+0, -0x1.4b309d25957e3p-54},
    {0x1.5342b569d4f82p+0, -0x1.07abe1db13cadp-55},
    {0x1.56f4736b527dap+0, 0x1.9bb2c011d93adp-54},
    {0x1.5ab07dd485429p+0, 0x1.6324c054647adp-54},
    {0x1.5e76f15ad2148p+0, 0x1.ba6f93080e65ep-54},
    {0x1.6247eb03a5585p+0, -0x1.383c17e40b497p-54},
    {0x1.6623882552225p+0, -0x1.bb60987591c34p-54},
    {0x1.6a09e667f3bcdp+0, -0x1.bdd3413b26456p-54},
    {0x1.6dfb23c651a2fp+0, -0x1.bbe3a683c88abp-57},
    {0x1.71f75e8ec5f74p+0, -0x1.16e4786887a99p-55},
    {0x1.75feb564267c9p+0, -0x1.0245957316dd3p-54},
    {0x1.7a11473eb0187p+0, -0x1.41577ee04992fp-55},
    {0x1.7e2f336cf4e62p+0, 0x1.05d02ba15797ep-56},
    {0x1.82589994cce13p+0, -0x1.d4c1dd41532d8p-54},
    {0x1.868d99b4492edp+0, -0x1.fc6f89bd4f6bap-54},
    {0x1.8ace5422aa0dbp+0, 0x1.6e9f156864b27p-54},
    {0x1.8f1ae99157736p+0, 0x1.5cc13a2e3976cp-55},
    {0x1.93737b0cdc5e5p+0, -0x1.75fc781b57ebcp-57},
    {0x1.97d829fde4e50p+0, -0x1.d185b7c1b85d1p-54},
    {0x1.9c49182a3f090p+0, 0x1.c7c46b071f2bep-56},
    {0x1.a0c667b5de565p+0, -0x1.359495d1cd533p-54},
    {0x1.a5503b23e255dp+0, -0x1.d2f6edb8d41e1p-54},
    {0x1.a9e6b5579fdbfp+0, 0x1.0fac90ef7fd31p-54},
    {0x1.ae89f995ad3adp+0, 0x1.7a1cd345dcc81p-54},
    {0x1.b33a2b84f15fbp+0, -0x1.2805e3084d708p-57},
    {0x1.b7f76f2fb5e47p+0, -0x1.5584f7e54ac3bp-56},
    {0x1.bcc1e904bc1d2p+0, 0x1.23dd07a2d9e84p-55},
    {0x1.c199bdd85529cp+0, 0x1.11065895048ddp-55},
    {0x1.c67f12e57d14bp+0, 0x1.2884dff483cadp-54},
    {0x1.cb720dcef9069p+0, 0x1.503cbd1e949dbp-56},
    {0x1.d072d4a07897cp+0, -0x1.cbc3743797a9cp-54},
    {0x1.d5818dcfba487p+0, 0x1.2ed02d75b3707p-55},
    {0x1.da9e603db3285p+0, 0x1.c2300696db532p-54},
    {0x1.dfc97337b9b5fp+0, -0x1.1a5cd4f184b5cp-54},
    {0x1.e502ee78b3ff6p+0, 0x1.39e8980a9cc8fp-55},
    {0x1.ea4afa2a490dap+0, -0x1.e9c23179c2893p-54},
    {0x1.efa1bee615a27p+0, 0x1.dc7f486a4b6b0p-54},
    {0x1.f50765b6e4540p+0, 0x1.9d3e12dd8a18bp-54},
    {0x1.fa7c1819e90d8p+0, 0x1.74853f3a5931ep-55},
};

// ln x = hi + lo for a positive finite x: x = 2^e m, m in [1, 2), c = 1 + j/64 <= m < c + 1/64,
// ln x = e ln 2 + ln c + 2 atanh(s), s = (m - c) / (m + c) in [0, 1/128], the series to s^9.
DoubleDouble log_dd(double x) {
  std::uint64_t b = bits_of(x);
  int e = static_cast<int>(b >> 52) - 1023;
  if (e == -1023) {  // subnormal: scale into the normal range
    b = bits_of(x * 0x1p54);
    e = static_cast<int>(b >> 52) - 1023 - 54;
  }
  const int j = static_cast<int>((b >> 46) & 63);
  const double m = from_bits((b & 0x000fffffffffffffull) | 0x3ff0000000000000ull);
  const double c = 1.0 + j / 64.0;
  const double f = m - c;  // exact
  double dh, dl, p, pe;
  two_sum(m, c, dh, dl);
  const double sh = f / dh;
  two_prod(sh, dh, p, pe);
  const double sl = (((f - p) - pe) - sh * dl) / dh;  // s = sh + sl
  const double s2 = sh * sh;
  const double series = (sh * s2) * (2.0 / 3.0 + s2 * (2.0 / 5.0 + s2 * (2.0 / 7.0 + s2 * (2.0 / 9.0))));
  const double de = e;
  double a, ea, h, eh, hi, lo;
  two_sum(de * kLn2Hi, kLogTable[j].hi, a, ea);
  two_sum(a, 2.0 * sh, h, eh);
  two_sum(h, (ea + eh) + (((de * kLn2Lo + kLogTable[j].lo) + 2.0 * sl) + series), hi, lo);
  return {hi, lo};
}

// exp(yh + yl), |yl| <= ulp(yh): y = (64 k + j) ln2/64 + t, |t| <= ln2/128 (1 + 2^-40),
// exp(y) = 2^k 2^(j/64) exp(t), exp(t) - 1 by its series to t^7 (remainder < 2^-74).
double exp_dd(double yh, double yl) {
  if (yh != yh) return yh;
  if (yh > 710.0) return kInf;
  if (yh < -746.0) return 0.0;
  const double kd = nearest_int(yh * k64OverLn2);
  const int n = static_cast<int>(kd);
  const int j = n & 63;
  int k = (n - j) / 64;
  double th, tl;
  two_sum(yh - kd * kE1, -(kd * kE2), th, tl);  // yh - kd kE1 is exact (Sterbenz)
  tl += yl;
  const double rest =
      (th * th) * (0.5 + th * (1.0 / 6.0 + th * (1.0 / 24.0 + th * (1.0 / 120.0 + th * (1.0 / 720.0 + th * (1.0 / 5040.0)))))) +
      tl * (1.0 + th);  // exp(th + tl) - 1 - th
  const DoubleDouble T = kExp2Table[j];
  double v = T.hi + (T.hi * th + (T.hi * rest + T.lo * (1.0 + th)));
  // v in [1, 2.03): scale by 2^k in two exact steps, the last one rounding into subnormals.
  if (k > 1000) {
    v *= 0x1p1000;
    k -= 1000;
  } else if (k < -1000) {
    v *= 0x1p-1000;
    k += 1000;
  }
  return v * pow2(k);
}

}  // namespace

SinCos sincos(double x) {
  if (abs_of(x) < kTiny) return {x, 1.0};
  if (!(abs_of(x) <= kTrigMax)) return {kNaN, kNaN};
  const Reduced r = reduce(x);
  const double s = sin_kernel(r.hi, r.lo), c = cos_kernel(r.hi, r.lo);
  switch (r.quadrant) {
    case 0: return {s, c};
    case 1: return {c, -s};
    case 2: return {-s, -c};
    default: return {-c, s};
  }
}

double sin(double x) {
  if (abs_of(x) < kTiny) return x;
  if (!(abs_of(x) <= kTrigMax)) return kNaN;
  const Reduced r = reduce(x);
  switch (r.quadrant) {
    case 0: return sin_kernel(r.hi, r.lo);
    case 1: return cos_kernel(r.hi, r.lo);
    case 2: return -sin_kernel(r.hi, r.lo);
    default: return -cos_kernel(r.hi, r.lo);
  }
}

double cos(double x) {
  if (abs_of(x) < kTiny) return 1.0;
  if (!(abs_of(x) <= kTrigMax)) return kNaN;
  const Reduced r = reduce(x);
  switch (r.quadrant) {
    case 0: return cos_kernel(r.hi, r.lo);
    case 1: return -sin_kernel(r.hi, r.lo);
    case 2: return -cos_kernel(r.hi, r.lo);
    default: return sin_kernel(r.hi, r.lo);
  }
}

double pow_pos(double x, double r) {
  if (r == 0.0) return 1.0;
  if (!(x >= 0.0) || r != r) return kNaN;
  if (x == 0.0) return r > 0.0 ? 0.0 : kInf;
  if (x == kInf) return r > 0.0 ? kInf : 0.0;
  const DoubleDouble l = log_dd(x);
  double yh, yl;
  two_prod(r, l.hi, yh, yl);
  return exp_dd(yh, yl + r * l.lo);
}

}  // namespace flexarm::reproducible
