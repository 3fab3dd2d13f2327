#include "core/cube_root.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

namespace {

// Doubles of every kind: random bit patterns over the whole range (both signs, every exponent), the
// balloon's own range (volumes 1e-2..1e6 m^3 and their squares' shares), zeros, subnormals, the
// ends of the normal range, infinities and NaN.
std::vector<double> inputs() {
    std::vector<double> x{0.0,
                          -0.0,
                          1.0,
                          -1.0,
                          8.0,
                          27.0,
                          -27.0,
                          0.125,
                          1e-310,
                          -4.9e-324,
                          std::numeric_limits<double>::min(),
                          std::numeric_limits<double>::max(),
                          -std::numeric_limits<double>::max(),
                          std::numeric_limits<double>::infinity(),
                          -std::numeric_limits<double>::infinity(),
                          std::numeric_limits<double>::quiet_NaN()};
    std::mt19937_64 bits(20261221);
    for (int i = 0; i < 1000000; ++i) x.push_back(std::bit_cast<double>(bits()));
    std::uniform_real_distribution<double> volume_m3(1e-2, 1e6);
    for (int i = 0; i < 200000; ++i) x.push_back(volume_m3(bits));
    for (int i = 0; i < 1000; ++i) x.push_back(std::ldexp(1.0, i - 500));  // every exponent's remainder by 3
    return x;
}

}  // namespace

// The truth is the root itself: y is within k ulp of x^(1/3) when x lies between the cubes of y -+ k ulp
// (the cube is monotone). glibc's cbrt, and so this one, is not correctly rounded: 3.4 ulp at worst over
// 2e7 random doubles (its root of 27 is 3 + 1 ulp); k = 4. The cubes are taken in long double (64-bit
// mantissa), whose rounding (2^-63 relative) is far below the spacing of those cubes (about 3 * 2^-52).
TEST(CubeRoot, IsWithinFourUlpOfTheTrueRoot) {
    long n_checked = 0;
    for (const double x : inputs()) {
        if (!std::isnormal(x)) continue;
        const double y = bdisp::cube_root(x);
        const double ulp = std::nextafter(std::abs(y), std::numeric_limits<double>::infinity()) - std::abs(y);
        const auto cube = [](double v) { return static_cast<long double>(v) * v * v; };
        const long double a = cube(y - 4.0 * ulp), b = cube(y + 4.0 * ulp);
        ASSERT_TRUE(std::min(a, b) <= x && x <= std::max(a, b)) << std::hexfloat << x << " gave " << y;
        ++n_checked;
    }
    EXPECT_GT(n_checked, 1000000);
    for (const double x : {8.0, 0.125, 27.0, 1e-300, 3.7e5}) EXPECT_EQ(bdisp::cube_root(-x), -bdisp::cube_root(x)) << x;
}

// The simulator's results keep their bits only if the cube root does: on the glibc whose arithmetic it
// follows (Debian 12's 2.36; the same dbl-64 s_cbrt.c through 2.40), every double, zeros, subnormals,
// infinities and NaN included, gives std::cbrt's bits.
TEST(CubeRoot, GivesTheBitsOfGlibcsCbrt) {
#if defined(__GLIBC__) && __GLIBC__ == 2 && __GLIBC_MINOR__ <= 40
    long n_different = 0;
    for (const double x : inputs()) {
        const double want = std::cbrt(x), got = bdisp::cube_root(x);
        if (std::isnan(want)) {
            EXPECT_TRUE(std::isnan(got));
            continue;
        }
        if (std::bit_cast<std::uint64_t>(got) != std::bit_cast<std::uint64_t>(want)) {
            if (n_different < 5) ADD_FAILURE() << std::hexfloat << x << ": " << got << " against std::cbrt's " << want;
            ++n_different;
        }
    }
    EXPECT_EQ(n_different, 0);
#else
    GTEST_SKIP() << "not glibc 2.x up to 2.40, whose cbrt core/cube_root.hpp follows";
#endif
}
