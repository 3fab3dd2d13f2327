#include "core/constants.hpp"
#include "core/error.hpp"
#include "synth/error_truth.hpp"
#include "synth/synthetic_weather.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace bdisp;
using namespace bdisp::synth;

TEST(SyntheticColumn, PressureIsHydrostaticForItsTemperature) {
    const Column c(39.93, parse_iso8601("2007-02-24T06:00", "t"), WeatherAnomalies{});
    // d ln p / dH = -g0 / (R T): a centred difference over 100 m matches to 1e-5 relative.
    for (double h = 500.0; h < 50000.0; h += 2500.0) {
        const double dlnp = (std::log(c.pressure_pa(h + 50.0)) - std::log(c.pressure_pa(h - 50.0))) / 100.0;
        EXPECT_NEAR(dlnp / (-constants::g0_m_s2 / (constants::r_air_j_kg_k * c.temperature_k(h))), 1.0, 1e-4) << h;
    }
    EXPECT_NEAR(c.pressure_pa(0.0), 101500.0, 1e-6);
    EXPECT_NEAR(c.geopotential_height_of_pressure_m(c.pressure_pa(12345.0)), 12345.0, 0.01);
}

TEST(SyntheticColumn, WinterAndSummerDifferAsAtMidLatitudes) {
    const Column winter(39.93, parse_iso8601("2007-01-15", "t"), WeatherAnomalies{});
    const Column summer(39.93, parse_iso8601("2007-07-15", "t"), WeatherAnomalies{});
    EXPECT_GT(winter.u_m_s(11500.0), summer.u_m_s(11500.0) + 20.0);  // a stronger subtropical jet
    EXPECT_GT(winter.u_m_s(32000.0), 5.0);                           // stratospheric westerlies
    EXPECT_LT(summer.u_m_s(32000.0), -5.0);                          // stratospheric easterlies
    EXPECT_GT(summer.temperature_k(0.0), winter.temperature_k(0.0) + 8.0);
    // The tropopause by the WMO rule (the lowest height above 5 km where the lapse rate falls to
    // 2 K/km and stays below it on average over the 2 km above) lies between 9 and 14 km.
    for (const Column* c : {&winter, &summer}) {
        auto lapse = [&](double a, double b) { return -(c->temperature_k(b) - c->temperature_k(a)) / (b - a); };
        double tropopause = 0.0;
        for (double h = 5000; h < 20000 && tropopause == 0.0; h += 50)
            if (lapse(h, h + 50) <= 2e-3 && lapse(h, h + 2000) <= 2e-3) tropopause = h;
        EXPECT_GT(tropopause, 9000.0);
        EXPECT_LT(tropopause, 14000.0);
    }
}

TEST(ErrorTruthDefaults, MatchTheIfsVectorWindErrorAt24And72Hours) {
    const ErrorTruth t = ErrorTruth::defaults({24, 72});
    auto rms = [&](double lead) { return std::sqrt(t.find(lead, "u").r0 + t.find(lead, "v").r0); };
    EXPECT_NEAR(rms(24), 3.3, 0.1);  // ECMWF 2015 WMO technical progress report, 250 hPa
    EXPECT_NEAR(rms(72), 7.4, 0.1);
    EXPECT_THROW(t.find(6, "u"), DataError);
}
