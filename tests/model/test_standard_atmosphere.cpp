#include "core/constants.hpp"
#include "model/standard_atmosphere.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace bdisp;
using namespace bdisp::model;

// Values of the published U.S. Standard Atmosphere 1976 table (NOAA-S/T 76-1562), geometric altitude.
struct TableRow {
    double altitude_m, temperature_k, pressure_pa, density_kg_m3;
};
constexpr TableRow table[] = {
    {0.0, 288.150, 1.01325e5, 1.2250},       {5000.0, 255.676, 5.4048e4, 7.3643e-1},
    {10000.0, 223.252, 2.6500e4, 4.1351e-1}, {11000.0, 216.774, 2.2700e4, 3.6480e-1},
    {20000.0, 216.650, 5.5293e3, 8.8910e-2}, {30000.0, 226.509, 1.1970e3, 1.8410e-2},
    {40000.0, 250.350, 2.8714e2, 3.9957e-3},
};

TEST(StandardAtmosphere, MatchesPublishedTable) {
    for (const auto& row : table) {
        const AtmosphereState s = ussa1976(row.altitude_m);
        EXPECT_NEAR(s.temperature_k, row.temperature_k, 0.002) << row.altitude_m;
        // The table prints 5 significant digits.
        EXPECT_NEAR(s.pressure_pa / row.pressure_pa, 1.0, 1e-4) << row.altitude_m;
        EXPECT_NEAR(s.density_kg_m3 / row.density_kg_m3, 1.0, 1e-4) << row.altitude_m;
    }
}

TEST(StandardAtmosphere, PressureInversionRoundTrips) {
    for (double h = -1000.0; h < 80000.0; h += 1234.5) {
        const double p = ussa1976_at_geopotential(h).pressure_pa;
        EXPECT_NEAR(ussa1976_geopotential_of_pressure(p), h, 1e-6 * (1.0 + std::abs(h))) << h;
    }
}

TEST(GeopotentialConversion, InvertsAndGrowsFasterThanGeopotential) {
    EXPECT_NEAR(geometric_from_geopotential_height_m(geopotential_height_from_geometric_m(30000.0)), 30000.0, 1e-9);
    // 30 km geometric is 29,859 gpm (USSA 1976 table).
    EXPECT_NEAR(geopotential_height_from_geometric_m(30000.0), 29859.0, 1.0);
}
