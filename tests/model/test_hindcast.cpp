// One hindcast case (model/hindcast.hpp, docs/verification.md). Truths: a forecast equal to the
// analyses makes no error; a wind error constant in altitude and time moves the balloon by it times
// the time aloft (the vertical motion does not see the wind); the wind part of LinCov's covariance is
// the integral of the wind error along the ascent, which Eq. (10) computes by quadrature: the two agree.

#include "core/datetime.hpp"
#include "core/site_profile.hpp"
#include "model/balloon.hpp"
#include "model/hindcast.hpp"
#include "model/standard_atmosphere.hpp"
#include "tests/support/synth_models.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

using namespace bdisp;
using namespace bdisp::model;

namespace {

const UtcSeconds launch = parse_iso8601("2007-02-24T06:00Z", "test");

Balloon sample() { return load_balloon(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json"); }

// Standard air with a wind that turns and grows with altitude, valid at `valid`; `du_m_s` added to u.
SiteProfile profile(UtcSeconds valid, double du_m_s) {
    SiteProfile p;
    p.key.kind = ProfileKind::analysis;
    p.key.base_time = valid;
    p.level_type = "csv";
    for (double z = 0.0; z <= 40000.0; z += 250.0) {
        const AtmosphereState s = ussa1976(z);
        const double speed = 5.0 + 20.0 * std::exp(-std::pow((z - 11000.0) / 4000.0, 2));
        p.levels.push_back(
            {s.pressure_pa, z, speed * std::cos(z / 9000.0) + du_m_s, speed * std::sin(z / 9000.0), s.temperature_k});
    }
    return p;
}

std::vector<SiteProfile> steps(double du_m_s) {
    std::vector<SiteProfile> v;
    for (UtcSeconds t = launch - 6 * 3600; t <= launch + 12 * 3600; t += 6 * 3600) v.push_back(profile(t, du_m_s));
    return v;
}

const std::vector<double> altitudes{10000.0, 20000.0, 29000.0};

}  // namespace

TEST(Hindcast, AForecastEqualToTheAnalysesMakesNoError) {
    const HindcastResult h =
        fly_hindcast(sample(), steps(0.0), steps(0.0), launch, test::synth_lead18_models(0.0), altitudes);
    ASSERT_EQ(h.rows.size(), altitudes.size()) << h.note;
    for (const auto& r : h.rows) {
        EXPECT_EQ(r.east_m, 0.0);
        EXPECT_EQ(r.north_m, 0.0);
        EXPECT_EQ(r.time_forecast_s, r.time_truth_s);
        EXPECT_GT(r.covariance.var_east_m2, 0.0);
        EXPECT_GT(r.covariance.var_north_m2, 0.0);
        EXPECT_GT(r.paper.var_east_m2, 0.0);
    }
}

TEST(Hindcast, AConstantWindErrorMovesTheBalloonByItTimesTheTimeAloft) {
    const double du = 3.0;
    const HindcastResult h =
        fly_hindcast(sample(), steps(0.0), steps(du), launch, test::synth_lead18_models(0.0), altitudes);
    ASSERT_EQ(h.rows.size(), altitudes.size()) << h.note;
    for (const auto& r : h.rows) {
        // The vertical motion sees the wind only through the sun (the truth balloon, further east, sees it
        // a little higher at dawn): the same time aloft to 0.1%.
        EXPECT_NEAR(r.time_truth_s, r.time_forecast_s, 1e-3 * r.time_forecast_s) << r.altitude_m;
        // Both balloons move with the air: the truth one drifts du further east every second.
        EXPECT_NEAR(r.east_m, du * r.time_forecast_s, 0.005 * du * r.time_forecast_s) << r.altitude_m;
        EXPECT_NEAR(r.north_m, 0.0, 0.005 * du * r.time_forecast_s) << r.altitude_m;
    }
}

TEST(Hindcast, LinCovsWindTermIsEq10sIntegralOfTheWindError) {
    const PropagationModels models = test::synth_lead18_models(0.0);
    const HindcastResult lincov = fly_hindcast(sample(), steps(0.0), steps(0.0), launch, models, altitudes);
    const HindcastResult eq10 =
        fly_hindcast(sample(), steps(0.0), steps(0.0), launch, models, altitudes, HindcastMethod::eq10_numeric);
    const HindcastResult analytic =
        fly_hindcast(sample(), steps(0.0), steps(0.0), launch, models, altitudes, HindcastMethod::eq10_analytic);
    ASSERT_EQ(lincov.rows.size(), altitudes.size());
    ASSERT_EQ(eq10.rows.size(), altitudes.size());
    ASSERT_EQ(analytic.rows.size(), altitudes.size());
    for (std::size_t i = 0; i < altitudes.size(); ++i) {
        const auto &l = lincov.rows[i], &e = eq10.rows[i], &a = analytic.rows[i];
        // Within Eq. (10)'s quadrature on the 60 s samples (measured: 0.3-2.0%).
        std::printf("%5.0f m: wind variance LinCov / Eq. (10): east %.4f north %.4f\n", altitudes[i],
                    l.wind_only.var_east_m2 / e.wind_only.var_east_m2,
                    l.wind_only.var_north_m2 / e.wind_only.var_north_m2);
        EXPECT_NEAR(l.wind_only.var_east_m2 / e.wind_only.var_east_m2, 1.0, 0.03) << altitudes[i];
        EXPECT_NEAR(l.wind_only.var_north_m2 / e.wind_only.var_north_m2, 1.0, 0.03) << altitudes[i];
        // The paper's ellipse is the same in every method: Eq. (10) with the analytic sensitivities.
        EXPECT_EQ(l.paper.var_east_m2, a.covariance.var_east_m2) << altitudes[i];
        EXPECT_EQ(e.paper.var_north_m2, a.covariance.var_north_m2) << altitudes[i];
        EXPECT_EQ(a.paper.cov_m2, 0.0);
    }
}
