// depthcue sim: deterministic arithmetic helpers.
//
// The synthetic camera promises the same bytes for the same configuration on every
// machine (x86-64, aarch64). libm's transcendental functions are not bit-identical
// across platforms (glibc picks FMA variants at run time on x86), so the renderer uses
// only + - * / sqrt (IEEE-exact), integer hashing and the small polynomials below;
// the target is compiled with -ffp-contract=off so that no a*b+c is fused on one
// machine and not on another.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace depthcue::sim::detail {

// --- integer hashing / random numbers ---------------------------------------
inline std::uint32_t hash_u32(std::uint32_t x) {  // "lowbias32" (C. Wellons)
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}
inline std::uint32_t hash3(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  return hash_u32(a ^ hash_u32((b + 0x9e3779b9U) ^ hash_u32(c + 0x7f4a7c15U)));
}
/// Uniform in [0, 1) from a 32-bit hash (24 significant bits, exact in float).
inline float unit_float(std::uint32_t h) { return static_cast<float>(h >> 8) * (1.0f / 16777216.0f); }

/// SplitMix64: the layout generator's random stream.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) {
    return lo + (hi - lo) * (static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0));
  }
  /// Uniform integer in [lo, hi] (inclusive).
  int range(int lo, int hi) { return lo + static_cast<int>(next() % static_cast<std::uint64_t>(hi - lo + 1)); }
  bool chance(double p) { return uniform(0.0, 1.0) < p; }
  std::uint32_t u32() { return static_cast<std::uint32_t>(next() >> 32); }

 private:
  std::uint64_t state_;
};

// --- deterministic trigonometry (double, ~1e-15 absolute error) -------------
inline void det_sincos(double x, double& s, double& c) {
  // x = k * pi/2 + r, |r| <= pi/4 (Cody-Waite split of pi/2).
  constexpr double kTwoOverPi = 0.63661977236758134308;
  constexpr double kPio2Hi = 1.57079632673412561417e+00;
  constexpr double kPio2Lo = 6.07710050650619224932e-11;
  const double k = std::nearbyint(x * kTwoOverPi);
  const double r = (x - k * kPio2Hi) - k * kPio2Lo;
  const double r2 = r * r;
  // Taylor series to r^17 / r^16: error < 1e-16 on |r| <= pi/4.
  double ps = 1.0 / 355687428096000.0;              // 1/17!
  ps = ps * r2 * -1.0 + 1.0 / 1307674368000.0;      // 1/15!
  ps = ps * r2 * -1.0 + 1.0 / 6227020800.0;         // 1/13!
  ps = ps * r2 * -1.0 + 1.0 / 39916800.0;           // 1/11!
  ps = ps * r2 * -1.0 + 1.0 / 362880.0;             // 1/9!
  ps = ps * r2 * -1.0 + 1.0 / 5040.0;               // 1/7!
  ps = ps * r2 * -1.0 + 1.0 / 120.0;                // 1/5!
  ps = ps * r2 * -1.0 + 1.0 / 6.0;                  // 1/3!
  const double sr = r - r * r2 * ps;
  double pc = 1.0 / 20922789888000.0;               // 1/16!
  pc = pc * r2 * -1.0 + 1.0 / 87178291200.0;        // 1/14!
  pc = pc * r2 * -1.0 + 1.0 / 479001600.0;          // 1/12!
  pc = pc * r2 * -1.0 + 1.0 / 3628800.0;            // 1/10!
  pc = pc * r2 * -1.0 + 1.0 / 40320.0;              // 1/8!
  pc = pc * r2 * -1.0 + 1.0 / 720.0;                // 1/6!
  pc = pc * r2 * -1.0 + 1.0 / 24.0;                 // 1/4!
  pc = pc * r2 * -1.0 + 0.5;                        // 1/2!
  const double cr = 1.0 - r2 * pc;
  const long q = static_cast<long>(k) & 3L;
  switch (q) {
    case 0: s = sr; c = cr; break;
    case 1: s = cr; c = -sr; break;
    case 2: s = -sr; c = -cr; break;
    default: s = -cr; c = sr; break;
  }
}
inline double det_sin(double x) { double s, c; det_sincos(x, s, c); return s; }
inline double det_cos(double x) { double s, c; det_sincos(x, s, c); return c; }
constexpr double kPi = 3.14159265358979323846;

// --- fast, deterministic log2 for mip level selection (error < 0.01) --------
inline float fast_log2(float x) {
  if (!(x > 1e-30f)) return -100.0f;  // also catches NaN
  std::uint32_t bits;
  std::memcpy(&bits, &x, 4);
  const int e = static_cast<int>((bits >> 23) & 255u) - 127;
  bits = (bits & 0x007fffffu) | 0x3f800000u;  // mantissa in [1, 2)
  float m;
  std::memcpy(&m, &bits, 4);
  const float t = m - 1.0f;
  // log2(1+t) ~ t * (1.4425 + t * (-0.7061 + t * 0.2635)) (max error ~0.005)
  return static_cast<float>(e) + t * (1.44254f + t * (-0.70612f + t * 0.26358f));
}

/// Clamp that maps NaN to `lo` (so that a float -> int conversion is always defined).
inline float clampf(float v, float lo, float hi) {
  if (!(v > lo)) return lo;
  if (!(v < hi)) return hi;
  return v;
}
inline int clampi(int v, int lo, int hi) { return v < lo ? lo : v > hi ? hi : v; }
inline float smooth01(float t) {
  t = clampf(t, 0.0f, 1.0f);
  return t * t * (3.0f - 2.0f * t);
}

// --- 3x3 rotations (the unrectified rig and the calibration board) ----------
using Mat3 = std::array<double, 9>;  // row-major

inline Mat3 mat3_mul(const Mat3& a, const Mat3& b) {
  Mat3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
  return r;
}
inline Mat3 mat3_transpose(const Mat3& a) { return {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]}; }

// The rotation of the rotation vector (rx, ry, rz) by Rodrigues' formula with the
// deterministic sin/cos (same bytes on every machine).
inline Mat3 rodrigues(double rx, double ry, double rz) {
  const double t = std::sqrt(rx * rx + ry * ry + rz * rz);
  if (t == 0.0) return {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const double kx = rx / t, ky = ry / t, kz = rz / t;
  double s = 0, c = 0;
  det_sincos(t, s, c);
  const double v = 1.0 - c;
  return {c + kx * kx * v,      kx * ky * v - kz * s, kx * kz * v + ky * s,
          ky * kx * v + kz * s, c + ky * ky * v,      ky * kz * v - kx * s,
          kz * kx * v - ky * s, kz * ky * v + kx * s, c + kz * kz * v};
}

}  // namespace depthcue::sim::detail
