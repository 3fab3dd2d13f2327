#include "core/constants.hpp"
#include "core/error.hpp"
#include "model/atmosphere_field.hpp"
#include "model/standard_atmosphere.hpp"
#include "model/sun.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

using namespace bdisp;
using namespace bdisp::model;

namespace {

// An isothermal, exponential atmosphere with linear winds, sampled every `dz_m`.
SiteProfile isothermal_profile(UtcSeconds valid, double t_k, double u0, double dz_m) {
    SiteProfile p;
    p.key.base_time = valid;
    p.level_type = "test";
    const double h = constants::r_air_j_kg_k * t_k / constants::g0_m_s2;
    for (double z = 0.0; z <= 40000.0; z += dz_m)
        p.levels.push_back({101325.0 * std::exp(-z / h), z, u0 + 1e-3 * z, -2.0, t_k});
    return p;
}

}  // namespace

TEST(WindProfile, InterpolatesLinearlyAndHoldsTheEnds) {
    const WindProfile w({{1000.0, 10.0, 0.0}, {0.0, 0.0, 4.0}});
    EXPECT_DOUBLE_EQ(w.at(250.0).u_m_s, 2.5);
    EXPECT_DOUBLE_EQ(w.at(250.0).v_m_s, 3.0);
    EXPECT_DOUBLE_EQ(w.at(-10.0).v_m_s, 4.0);
    EXPECT_DOUBLE_EQ(w.at(5000.0).u_m_s, 10.0);
    EXPECT_DOUBLE_EQ(WindProfile{}.at(3.0).u_m_s, 0.0);
    EXPECT_THROW(WindProfile({{0.0, 1.0, 1.0}, {0.0, 2.0, 2.0}}), DataError);
}

TEST(StandardAtmosphereField, IsUssa1976WithTheGivenWind) {
    const StandardAtmosphereField f(WindProfile::constant(7.0, -1.0));
    const AtmosphereSample s = f.at(40.0, 9.0, 30000.0, 0.0);
    EXPECT_NEAR(s.pressure_pa, 1197.0, 1.0);  // USSA 1976 table: 1.1970e3 Pa at 30 km
    EXPECT_NEAR(s.temperature_k, 226.509, 0.01);
    EXPECT_DOUBLE_EQ(s.u_m_s, 7.0);
    EXPECT_DOUBLE_EQ(s.v_m_s, -1.0);
}

TEST(ProfileAtmosphereField, LogPressureInterpolationIsExactForAnExponentialAtmosphere) {
    const ProfileAtmosphereField f({isothermal_profile(0, 250.0, 5.0, 1000.0)});
    const double h = constants::r_air_j_kg_k * 250.0 / constants::g0_m_s2;
    for (double z : {123.0, 5555.5, 29999.0}) {
        const AtmosphereSample s = f.at(0.0, 0.0, z, 0.0);
        EXPECT_NEAR(s.pressure_pa / (101325.0 * std::exp(-z / h)), 1.0, 1e-12) << z;
        EXPECT_NEAR(s.u_m_s, 5.0 + 1e-3 * z, 1e-12);
        EXPECT_NEAR(s.density_kg_m3, s.pressure_pa / (constants::r_air_j_kg_k * 250.0), 1e-15);
    }
    EXPECT_THROW(f.at(0.0, 0.0, 40001.0, 0.0), DataError);
}

TEST(ProfileAtmosphereField, InterpolatesLinearlyInTimeBetweenSteps) {
    const ProfileAtmosphereField f(
        {isothermal_profile(3600, 260.0, 10.0, 500.0), isothermal_profile(0, 240.0, 0.0, 500.0)});
    const AtmosphereSample mid = f.at(0.0, 0.0, 0.0, 900.0);  // a quarter of the way
    EXPECT_NEAR(mid.temperature_k, 245.0, 1e-12);
    EXPECT_NEAR(mid.u_m_s, 2.5, 1e-12);
    EXPECT_NEAR(f.at(0.0, 0.0, 0.0, -100.0).temperature_k, 240.0, 1e-12);  // before: first step
    EXPECT_NEAR(f.at(0.0, 0.0, 0.0, 1e6).temperature_k, 260.0, 1e-12);     // after: last step
}

TEST(ProfileAtmosphereField, FindsTheLevelBracketOfUnevenLevelsAsALinearScanDoes) {
    // Levels like pressure levels: dense near the ground, 2 km apart at the top, with a cluster of
    // three levels 1 m apart at 5 km (several in one bin of the field's index table). Each sample
    // must be the linear interpolation between the levels a plain scan finds around it.
    SiteProfile p;
    p.key.base_time = 0;
    p.level_type = "test";
    std::vector<double> z{-20.0, 0.0, 90.0, 300.0, 800.0, 1500.0, 3000.0, 4999.0, 5000.0, 5001.0, 9000.0, 16000.0};
    for (double h = 18000.0; h <= 34000.0; h += 2000.0) z.push_back(h);
    for (std::size_t k = 0; k < z.size(); ++k) {
        const double kk = static_cast<double>(k);
        p.levels.push_back(
            {101325.0 * std::exp(-z[k] / 7000.0), z[k], 3.0 + 0.2 * kk * kk, -1.0 - kk, 290.0 - 3.0 * kk});
    }
    const ProfileAtmosphereField f({p});
    std::vector<double> queries(z.begin(), z.end());  // exactly at every level too
    for (double h = -20.0; h <= 34000.0; h += 7.3) queries.push_back(h);
    for (double h : {4999.5, 5000.5, 5000.999999, 33999.999}) queries.push_back(h);
    for (double h : queries) {
        std::size_t hi = 1;
        while (hi + 1 < z.size() && z[hi] <= h) ++hi;  // the first level above h (the top one at the top)
        const double w = (h - z[hi - 1]) / (z[hi] - z[hi - 1]);
        const auto& a = p.levels[hi - 1];
        const auto& b = p.levels[hi];
        const AtmosphereSample s = f.at(0.0, 0.0, h, 0.0);
        EXPECT_NEAR(s.u_m_s, a.u_m_s + w * (b.u_m_s - a.u_m_s), 1e-12) << h;
        EXPECT_NEAR(s.v_m_s, a.v_m_s + w * (b.v_m_s - a.v_m_s), 1e-12) << h;
        EXPECT_NEAR(s.temperature_k, a.temperature_k + w * (b.temperature_k - a.temperature_k), 1e-11) << h;
        EXPECT_NEAR(s.pressure_pa / (101325.0 * std::exp(-h / 7000.0)), 1.0, 1e-12) << h;  // exact in ln p
    }
}

TEST(PerturbedAtmosphereField, ShiftsTemperatureAndScalesPressure) {
    const StandardAtmosphereField base;
    const PerturbedAtmosphereField f(base, 1.5, 0.01);
    const AtmosphereSample a = base.at(0, 0, 12000.0, 0), b = f.at(0, 0, 12000.0, 0);
    EXPECT_DOUBLE_EQ(b.temperature_k, a.temperature_k + 1.5);
    EXPECT_DOUBLE_EQ(b.pressure_pa, a.pressure_pa * 1.01);
    EXPECT_NEAR(b.density_kg_m3, b.pressure_pa / (constants::r_air_j_kg_k * b.temperature_k), 1e-15);
}

TEST(WmoTropopause, OfUssa1976IsTheElevenKilometreLayerTop) {
    // The lapse rate drops from 6.5 to 0 K/km at 11 km geopotential = 11019 m geometric.
    const double z = wmo_tropopause_m(StandardAtmosphereField{}, 0.0, 0.0, 0.0);
    EXPECT_NEAR(z, geometric_from_geopotential_height_m(11000.0), 50.0);
}

TEST(WmoTropopause, NeedsTwoKilometresOfSmallLapseAbove) {
    // A 1 km thin isothermal layer at 6-7 km, then 6.5 K/km again, then isothermal above 12 km.
    std::vector<double> z, t;
    double temp = 288.0;
    for (double h = 0.0; h <= 20000.0; h += 100.0) {
        z.push_back(h);
        t.push_back(temp);
        const bool small_lapse = (h >= 6000.0 && h < 7000.0) || h >= 12000.0;
        temp -= small_lapse ? 0.0 : 0.65;
    }
    EXPECT_NEAR(wmo_tropopause_m(z, t), 12000.0, 1e-9);
    std::vector<double> z2{0, 1000, 2000, 3000}, t2{288, 281.5, 275, 268.5};
    EXPECT_TRUE(std::isnan(wmo_tropopause_m(z2, t2, 0.0)));
}

TEST(SunPosition, NoonElevationOnTheSolsticeIsNinetyMinusLatitudePlusTilt) {
    // 2007-06-21 12:00 UTC at Greenwich (equation of time ~ -1.6 min: 0.4 deg of hour angle).
    const double t = 1182427200.0;
    const SunPosition s = sun_position(51.48, 0.0, t);
    EXPECT_NEAR(s.declination_rad / constants::deg_to_rad, 23.44, 0.1);
    EXPECT_NEAR(s.elevation_rad / constants::deg_to_rad, 90.0 - 51.48 + 23.44, 0.2);
    // Midnight: the sun is below the horizon by (90 - lat - decl).
    EXPECT_NEAR(sun_position(51.48, 0.0, t + 43200.0).elevation_rad / constants::deg_to_rad, -(90.0 - 51.48 - 23.44),
                0.3);
    // Equinox 2007-03-21 12:00 UTC: declination ~ 0.
    EXPECT_NEAR(sun_position(0.0, 0.0, 1174478400.0).declination_rad / constants::deg_to_rad, 0.0, 0.5);
    EXPECT_NEAR(s.distance_factor, 1.0 / (1.0163 * 1.0163), 0.002);  // aphelion is early July
}

TEST(SunCache, StaysWithinTheStatedBoundOfTheExactSeriesOverAYear) {
    // Every 7 min 13 s through 2007 (never aligned with the 10-min buckets), at three latitudes:
    // the bound stated in model/sun.hpp is 0.0018 deg of elevation for 10-min buckets.
    SunCache cache;
    double worst_deg = 0.0;
    for (double t = 1167609600.0; t < 1167609600.0 + 365.0 * 86400.0; t += 433.0)
        for (double lat : {-60.0, 0.0, 39.93}) {
            const double lon = 9.7 + 1e-6 * (t - 1167609600.0);  // the drift changes the longitude too
            const SunPosition exact = sun_position(lat, lon, t);
            const SunPosition fast = cache.at(lat, lon, t);
            worst_deg = std::max(worst_deg, std::abs(fast.elevation_rad - exact.elevation_rad) / constants::deg_to_rad);
            ASSERT_NEAR(fast.distance_factor, exact.distance_factor, 1e-5);
        }
    EXPECT_LT(worst_deg, 0.0018);
    EXPECT_GT(worst_deg, 0.0);  // the cache is really used
}

TEST(SunCache, DependsOnTheTimeAloneNotOnWhatWasAskedBefore) {
    SunCache a, b;
    const double t = 1182427200.0 + 123.4;
    b.at(39.9, 9.7, t - 5000.0);  // b holds another bucket first
    EXPECT_EQ(a.at(39.9, 9.7, t).elevation_rad, b.at(39.9, 9.7, t).elevation_rad);
}

TEST(SunCache, WithoutElevationGivesTheSameSineFromTheLatitudesSineAndCosine) {
    SunCache a, b;
    for (double t = 1182427200.0; t < 1182427200.0 + 86400.0; t += 1111.0) {
        const double lat = 39.93, lon = 9.7;
        const SunPosition full = a.at(lat, lon, t);
        const SunPosition s =
            b.without_elevation(std::sin(lat * constants::deg_to_rad), std::cos(lat * constants::deg_to_rad), lon, t);
        EXPECT_EQ(s.sin_elevation, full.sin_elevation);
        EXPECT_NEAR(s.sin_elevation, std::sin(full.elevation_rad), 1e-15);
        EXPECT_EQ(s.distance_factor, full.distance_factor);
        EXPECT_TRUE(std::isnan(s.elevation_rad));
    }
}
