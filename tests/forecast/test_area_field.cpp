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
