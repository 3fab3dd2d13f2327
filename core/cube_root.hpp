#pragma once
// The cube root of the simulator's right-hand side, inline (libm's cbrt is a call whose frexp and
// ldexp are most of its cost). Derivation (docs/model.md, "The cube root"):
//   |x| = m 2^e with m in [0.5, 1), read off the bits; e = 3q + r with r in {-2, ..., 2};
//   x^(1/3) = m^(1/3) 2^(r/3) 2^q, and 2^q is an exact power of two.
//   m^(1/3) ~ u0 = p(m), the degree-5 polynomial through the six Chebyshev nodes of [0.5, 1]
//   (tools/cube-root-coefficients.py computes it in exact rational arithmetic): |u0/m^(1/3) - 1| <= 1.8e-6.
//   One Halley step for v^3 = t, t = m 2^r, from v0 = u0 2^(r/3), in correction form:
//   v = v0 + v0 (t - v0^3) / (2 v0^3 + t). Halley's error is cubic, so 1.8e-6 (and the rounding of
//   2^(r/3)) becomes about 6e-18, below the double's rounding.
// Not correctly rounded: within 1 ulp of the true root over the tested doubles (test
// CubeRoot.IsWithinOneUlpOfTheTrueRoot). Zero, subnormal, inf and NaN go to std::cbrt.

#include <bit>
#include <cmath>
#include <cstdint>

namespace bdisp {

/// x^(1/3) for any double (negative x: -(-x)^(1/3)), within 1 ulp of the true root.
inline double cube_root(double x) noexcept {
    const auto bits = std::bit_cast<std::uint64_t>(x);
    const int biased_exponent = static_cast<int>((bits >> 52) & 0x7ffU);
    if (biased_exponent == 0 || biased_exponent == 0x7ff) return std::cbrt(x);
    // |x| = m 2^e with m in [0.5, 1).
    const int e = biased_exponent - 1022;
    const double m = std::bit_cast<double>((bits & 0x000fffffffffffffULL) | (std::uint64_t{1022} << 52));
    // p(m) by Horner, the coefficients of tools/cube-root-coefficients.py 5.
    const double u0 =
        0.37712437321255043 +
        m * (1.3203099421465034 +
             m * (-1.461354191385334 + m * (1.2486801266159304 + m * (-0.6136044246352456 + m * 0.12884498312209705))));
    // 2^(r/3) for r = e % 3 in {-2, ..., 2} (C++ truncates e / 3 towards zero, so r takes e's sign),
    // applied before the Halley step, which then corrects the factor's rounding too: the step solves
    // u^3 = t with t = m 2^r (exact: a power of two) from u0 2^(r/3).
    constexpr double cbrt2 = 1.2599210498948731648, sqr_cbrt2 = 1.5874010519681994748;
    constexpr double factor[5] = {1.0 / sqr_cbrt2, 1.0 / cbrt2, 1.0, cbrt2, sqr_cbrt2};
    constexpr double power_of_two[5] = {0.25, 0.5, 1.0, 2.0, 4.0};
    const int r = e % 3;
    const double t = m * power_of_two[2 + r];
    const double v0 = u0 * factor[2 + r];
    const double v0_cubed = v0 * v0 * v0;
    const double y = v0 + v0 * (t - v0_cubed) / (2.0 * v0_cubed + t);
    // 2^q with q = e / 3: |q| <= 341, a normal double, so the product is exact.
    const double scale = std::bit_cast<double>(static_cast<std::uint64_t>(e / 3 + 1023) << 52);
    return (x > 0.0 ? y : -y) * scale;
}

}  // namespace bdisp
