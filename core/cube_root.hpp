#pragma once
// The cube root of the simulator's right-hand side, inline: glibc's own arithmetic (the dbl-64
// s_cbrt.c of glibc 2.36, Debian 12's libm), whose frexp/ldexp calls are most of its cost, done here
// on the bits instead. A degree-6 polynomial u ~ x^(1/3) on the mantissa m in [0.5, 1), one Halley
// step u (u^3 + 2m) / (2u^3 + m), the exponent's remainder by 2^(1/3) or 2^(2/3), and the exponent's
// third as an exact power of two. For every normal x the same operations in the same order as glibc's,
// so the same bits as std::cbrt there (test CubeRoot.GivesTheBitsOfGlibcsCbrt); zero, subnormal, inf
// and NaN go to std::cbrt. Like glibc's, not correctly rounded: within 4 ulp of the true root (3.4 at
// worst over 2e7 random doubles; test CubeRoot.IsWithinFourUlpOfTheTrueRoot).

#include <bit>
#include <cmath>
#include <cstdint>

namespace bdisp {

/// x^(1/3) for any double (negative x: -(-x)^(1/3)); about twice as fast as glibc 2.36's cbrt.
inline double cube_root(double x) noexcept {
    const auto bits = std::bit_cast<std::uint64_t>(x);
    const int biased_exponent = static_cast<int>((bits >> 52) & 0x7ffU);
    if (biased_exponent == 0 || biased_exponent == 0x7ff) return std::cbrt(x);
    // frexp(|x|): x = m 2^e with m in [0.5, 1).
    const int e = biased_exponent - 1022;
    const double m = std::bit_cast<double>((bits & 0x000fffffffffffffULL) | (std::uint64_t{1022} << 52));
    const double u = (0.354895765043919860 +
                      ((1.50819193781584896 +
                        ((-2.11499494167371287 +
                          ((2.44693122563534430 +
                            ((-1.83469277483613086 + (0.784932344976639262 - 0.145263899385486377 * m) * m) * m)) *
                           m)) *
                         m)) *
                       m));
    const double u3 = u * u * u;
    constexpr double cbrt2 = 1.2599210498948731648, sqr_cbrt2 = 1.5874010519681994748;
    constexpr double factor[5] = {1.0 / sqr_cbrt2, 1.0 / cbrt2, 1.0, cbrt2, sqr_cbrt2};
    const double y = u * (u3 + 2.0 * m) / (2.0 * u3 + m) * factor[2 + e % 3];
    // ldexp(y, e / 3): |e / 3| <= 341, so 2^(e/3) is a normal double and the product is exact.
    const double scale = std::bit_cast<double>(static_cast<std::uint64_t>(e / 3 + 1023) << 52);
    return (x > 0.0 ? y : -y) * scale;
}

}  // namespace bdisp
