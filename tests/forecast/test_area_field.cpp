#include "core/constants.hpp"
#include "core/error.hpp"
#include "forecast/forecast_profiles.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace bdisp;
using namespace bdisp::model;
using namespace bdisp::forecast;

namespace {

// A 3 x 4 lattice whose u, v, T are linear in (lat, lon) and whose ln p is linear too, so that
// bilinear interpolation reproduces them exactly. The pressure is a plausible field: 1000 hPa at
// the ground at 40N, 1 % more per degree south (about 10 hPa per 111 km, as near a deep
// storm), a 7 km scale height: 990-1010 hPa at the ground, 0.3 hPa at 40 km.
ForecastLattice linear_lattice() {
    ForecastLattice l;
    l.lats_deg = {39.0, 40.0, 41.0};
    l.lons_deg = {9.0, 9.5, 10.0, 10.5};
    for (double la : l.lats_deg)
        for (double lo : l.lons_deg) {
            SiteProfile p;
            for (double z : {0.0, 10000.0, 40000.0})
                p.levels.push_back(
                    {1e5 * std::exp(-z / 7000.0 - 0.01 * (la - 40.0)), z, 2.0 * la + lo, -lo, 250.0 + la - lo});
            l.sites.push_back({p});
        }
    return l;
}

}  // namespace

TEST(AreaAtmosphereField, BilinearInLatitudeAndLongitudeIsExactForLinearFields) {
    const AreaAtmosphereField f(linear_lattice());
    const AtmosphereSample s = f.at(40.3, 9.8, 5000.0, 0.0);
    EXPECT_NEAR(s.u_m_s, 2.0 * 40.3 + 9.8, 1e-12);
    EXPECT_NEAR(s.v_m_s, -9.8, 1e-12);
    EXPECT_NEAR(s.temperature_k, 250.0 + 40.3 - 9.8, 1e-12);
    EXPECT_NEAR(std::log(s.pressure_pa), std::log(1e5) - 5000.0 / 7000.0 - 0.01 * (40.3 - 40.0), 1e-12);
    EXPECT_NEAR(s.density_kg_m3, s.pressure_pa / (constants::r_air_j_kg_k * s.temperature_k), 1e-15);
    // The lattice's edges are inside, beyond them the trajectory has left the area.
    EXPECT_NO_THROW(f.at(41.0, 10.5, 100.0, 0.0));
    try {
        f.at(41.2, 9.8, 5000.0, 0.0);
        FAIL() << "expected DataError";
    } catch (const DataError& e) {
        EXPECT_NE(std::string(e.what()).find("leaves the forecast area"), std::string::npos) << e.what();
    }
}

TEST(AreaAtmosphereField, AnEmptyLatticePointEndsTheAreaThere) {
    ForecastLattice l = linear_lattice();
    l.sites[0].clear();  // 39N 9E: outside the grid
    const AreaAtmosphereField f(std::move(l));
    EXPECT_NO_THROW(f.at(40.5, 10.2, 1000.0, 0.0));
    EXPECT_THROW(f.at(39.5, 9.2, 1000.0, 0.0), DataError);
}

TEST(LatticeData, TheBoxOfThePointsWithAProfileAndTheEdgesItReaches) {
    ForecastLattice l = linear_lattice();
    const LatticeData whole = lattice_data(l);
    EXPECT_TRUE(whole.any);
    EXPECT_TRUE(whole.whole());
    // The forecast's grid ends at 10 E: the column 10.5 E is empty, the others reach the lattice's edges.
    for (std::size_t i = 0; i < l.lats_deg.size(); ++i) l.sites[i * l.lons_deg.size() + 3].clear();
    const LatticeData east = lattice_data(l);
    EXPECT_DOUBLE_EQ(east.lon_hi_deg, 10.0);
    EXPECT_DOUBLE_EQ(east.lon_lo_deg, 9.0);
    EXPECT_DOUBLE_EQ(east.lat_lo_deg, 39.0);
    EXPECT_DOUBLE_EQ(east.lat_hi_deg, 41.0);
    EXPECT_FALSE(east.east_edge);
    EXPECT_TRUE(east.west_edge && east.south_edge && east.north_edge && east.reaches_edge());
    // Only the centre points 40 N 9.5-10 E: the grid ends inside the lattice on every side.
    for (std::size_t k = 0; k < l.sites.size(); ++k)
        if (k != 5 && k != 6) l.sites[k].clear();
    const LatticeData inner = lattice_data(l);
    EXPECT_DOUBLE_EQ(inner.lat_lo_deg, 40.0);
    EXPECT_DOUBLE_EQ(inner.lat_hi_deg, 40.0);
    EXPECT_DOUBLE_EQ(inner.lon_lo_deg, 9.5);
    EXPECT_DOUBLE_EQ(inner.lon_hi_deg, 10.0);
    EXPECT_FALSE(inner.reaches_edge());
    for (auto& s : l.sites) s.clear();
    EXPECT_FALSE(lattice_data(l).any);
}

TEST(AreaAtmosphereField, LeavingTheForecastsGridInsideTheDecodedAreaNamesWhereTheGridEnds) {
    ForecastLattice l = linear_lattice();
    for (std::size_t i = 0; i < l.lats_deg.size(); ++i) l.sites[i * l.lons_deg.size() + 3].clear();
    const AreaAtmosphereField f(std::move(l));
    try {
        f.at(40.0, 10.2, 1000.0, 0.0);
        FAIL() << "expected DataError";
    } catch (const DataError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("leaves the forecast area"), std::string::npos) << what;
        EXPECT_NE(what.find("decoded area 39.00..41.00N, 9.00..10.50E"), std::string::npos) << what;
        EXPECT_NE(what.find("the forecast's profiles hold 39.00..41.00N, 9.00..10.00E of it"), std::string::npos)
            << what;
        // The grid reaches the lattice's edge on three sides: a wider decode may hold more.
        EXPECT_EQ(what.find("grid ends there"), std::string::npos) << what;
    }
}
