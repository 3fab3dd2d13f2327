#include "core/error.hpp"
#include "stats/error_profile.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace bdisp;
using namespace bdisp::stats;

namespace {

// Isothermal atmosphere: p(z) = p0 exp(-z/H), so ln p is exactly linear in z.
SiteProfile isothermal(double p0, double scale_height_m, std::vector<double> z, double u0 = 0.0) {
    SiteProfile p;
    p.level_type = "isobaric";
    for (double zi : z) p.levels.push_back({p0 * std::exp(-zi / scale_height_m), zi, u0 + 0.01 * zi, -2.0, 250.0});
    return p;
}

}  // namespace

TEST(Interpolation, LnPressureIsExactForIsothermalLayers) {
    const auto p = isothermal(100000.0, 7000.0, {0.0, 3000.0, 11000.0, 20000.0});
    const std::vector<double> z{0.0, 1234.5, 15000.0, 20000.0, 21000.0 /* extrapolated */};
    const auto v = interpolate_profile(p, z);
    for (std::size_t i = 0; i < z.size(); ++i) {
        EXPECT_NEAR(v[i][index_of(Variable::p)], 100000.0 * std::exp(-z[i] / 7000.0), 1e-9 * 100000.0) << z[i];
        EXPECT_NEAR(v[i][index_of(Variable::u)], 0.01 * z[i], 1e-9);  // linear u is reproduced
        EXPECT_DOUBLE_EQ(v[i][index_of(Variable::t)], 250.0);
    }
}

// A forecast whose whole column is displaced: at fixed altitude its pressure error is
// p0' exp(-z/H) - p0 exp(-z/H), known in closed form.
TEST(ErrorProfiles, PressureErrorIsAtFixedAltitude) {
    const auto an = isothermal(100000.0, 7000.0, {10.0, 2000.0, 5000.0, 9000.0});
    const auto fc = isothermal(100500.0, 7000.0, {0.0, 2100.0, 4900.0, 9500.0}, 1.0);
    StatsOptions o;
    o.zmin_m = 0.0;
    o.zmax_m = 9000.0;
    o.dz_m = 1000.0;
    o.max_lag_m = 5000.0;
    const auto le = level_errors(fc, an, o);
    ASSERT_EQ(le.altitude_m.size(), 4u);
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(le.level_index[i], static_cast<int>(i));
        EXPECT_NEAR(le.error[i][index_of(Variable::p)], 500.0 * std::exp(-le.altitude_m[i] / 7000.0), 1e-6);
        EXPECT_NEAR(le.error[i][index_of(Variable::u)], 1.0, 1e-9);
        EXPECT_NEAR(le.error[i][index_of(Variable::t)], 0.0, 1e-12);
    }
    const auto ge = grid_errors(fc, an, o);
    ASSERT_EQ(ge[0].size(), 10u);
    for (int c = 0; c < 10; ++c)
        EXPECT_NEAR(ge[index_of(Variable::p)][static_cast<std::size_t>(c)], 500.0 * std::exp(-c * 1000.0 / 7000.0),
                    1e-6);
}

TEST(ErrorProfiles, LevelsOutsideTheRangeAreNotUsed) {
    const auto an = isothermal(100000.0, 7000.0, {100.0, 2000.0, 5000.0, 9000.0});
    StatsOptions o;
    o.zmin_m = 1000.0;
    o.zmax_m = 6000.0;
    const auto le = level_errors(an, an, o);
    ASSERT_EQ(le.level_index.size(), 2u);
    EXPECT_EQ(le.level_index[0], 1);
    EXPECT_EQ(le.level_index[1], 2);
}

TEST(ErrorProfiles, CoverageHonoursTheTolerance) {
    const auto p = isothermal(100000.0, 7000.0, {110.0, 2000.0, 34950.0});
    StatsOptions o;  // 0..35000 m
    EXPECT_FALSE(covers_range(p, o));
    o.coverage_tolerance_m = 100.0;  // 110 m is still above 0 + 100 m
    EXPECT_FALSE(covers_range(p, o));
    o.coverage_tolerance_m = 120.0;
    EXPECT_TRUE(covers_range(p, o));
}

TEST(ErrorProfiles, ProblemsAreNamed) {
    auto p = isothermal(100000.0, 7000.0, {0.0, 1000.0, 2000.0});
    EXPECT_FALSE(profile_problem(p));
    p.levels[2].altitude_m = 1000.0;
    EXPECT_NE(profile_problem(p)->find("not strictly increasing at level 2"), std::string::npos);
    p.levels[2].altitude_m = 3000.0;
    p.levels[1].pressure_pa = 0.0;
    EXPECT_NE(profile_problem(p)->find("pressure"), std::string::npos);
    p.levels.resize(1);
    EXPECT_TRUE(profile_problem(p));
}

TEST(Pairing, EachForecastMeetsTheAnalysisValidAtBasePlusLead) {
    std::vector<SiteProfile> fc(3), an(3);
    const UtcSeconds day = 86400;
    for (int i = 0; i < 3; ++i) {
        fc[static_cast<std::size_t>(i)].key = {ProfileKind::forecast, i * day, 18.0, 0};
        an[static_cast<std::size_t>(i)].key = {ProfileKind::analysis, i * day + 18 * 3600, 0.0, 0};
    }
    fc.push_back({});
    fc.back().key = {ProfileKind::forecast, 0, 6.0, 0};  // another lead: ignored
    an[2].key.base_time += 6 * 3600;                     // no analysis for the third forecast
    const auto pairing = match_pairs(fc, an, 18.0);
    ASSERT_EQ(pairing.pairs.size(), 2u);
    EXPECT_EQ(pairing.pairs[0].forecast, 0u);
    EXPECT_EQ(pairing.pairs[0].analysis, 0u);
    EXPECT_EQ(pairing.pairs[1].analysis, 1u);
    EXPECT_EQ(pairing.n_without_analysis, 1);
}
