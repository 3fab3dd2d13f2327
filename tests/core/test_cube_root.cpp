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
// (the cube is monotone). The cubes are taken in long double (64-bit mantissa), whose rounding (2^-63
// relative) is far below the spacing of those cubes (about 3 * 2^-52). k = 1 (core/cube_root.hpp: the
// polynomial's 1.8e-6 after Halley's cubic step is below the rounding; what is left is the rounding of
// the step's correction). glibc 2.36's cbrt is not this close: 3.4 ulp at worst (its root of 27 is 3 + 1 ulp).
TEST(CubeRoot, IsWithinOneUlpOfTheTrueRoot) {
    long n_checked = 0;
    for (const double x : inputs()) {
        if (!std::isnormal(x)) continue;
        const double y = bdisp::cube_root(x);
        const double ulp = std::nextafter(std::abs(y), std::numeric_limits<double>::infinity()) - std::abs(y);
        const auto cube = [](double v) { return static_cast<long double>(v) * v * v; };
        const long double a = cube(y - 1.0 * ulp), b = cube(y + 1.0 * ulp);
        ASSERT_TRUE(std::min(a, b) <= x && x <= std::max(a, b)) << std::hexfloat << x << " gave " << y;
        ++n_checked;
    }
    EXPECT_GT(n_checked, 1000000);
    for (const double x : {8.0, 0.125, 27.0, 1e-300, 3.7e5}) EXPECT_EQ(bdisp::cube_root(-x), -bdisp::cube_root(x)) << x;
    for (const double r : {2.0, 0.5, 3.0, 10.0, 1e5})
        EXPECT_EQ(bdisp::cube_root(r * r * r), r) << "exact cube of " << r;
}

// Zero, subnormals, infinities and NaN are std::cbrt's.
TEST(CubeRoot, SpecialValuesAreLibmsOwn) {
    for (const double x : inputs()) {
        if (std::isnormal(x)) continue;
        const double want = std::cbrt(x), got = bdisp::cube_root(x);
        if (std::isnan(want))
            EXPECT_TRUE(std::isnan(got));
        else
            EXPECT_EQ(std::bit_cast<std::uint64_t>(got), std::bit_cast<std::uint64_t>(want)) << std::hexfloat << x;
    }
}
