// bdisp disperse as users run it: a trajectory CSV and error models in, sigma.csv, summary.json,
// GeoJSON, KML and plots out; checked against the closed form of Eq. (10) for a constant ascent.

#include "tests/support/cli.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

using bdisp::test::run_bdisp;
using bdisp::test::slurp;
using bdisp::test::temp_dir;
namespace fs = std::filesystem;

namespace {

// A straight ascent at 5 m/s with a constant 20 m/s east wind, 10 s rows, and sensitivities.
fs::path write_trajectory(const fs::path& dir, double top_m, bool with_float) {
    const fs::path p = dir / "traj.csv";
    std::ofstream out(p);
    out << "time_s,altitude_m,lat_deg,lon_deg,v_east_m_s,v_north_m_s,v_up_m_s,t_air_k,p_air_pa,gas_mass_kg,dvz_dp,"
           "dvz_dt,dvz_dm\n";
    for (int i = 0; 50.0 * i <= top_m; ++i)
        out << 10.0 * i << "," << 50.0 * i << ",39.93," << 9.70 + 0.0023 * i
            << ",20,0,5,250,20000,792,-4e-5,0.01,0.002\n";
    if (with_float) out << 10.0 * (top_m / 50 + 1) << "," << top_m << ",39.93,10.5,20,0,0,250,1200,792,0,0,0\n";
    return p;
}

fs::path write_models(const fs::path& dir, double r0_u) {
    const fs::path p = dir / "models.json";
    std::ofstream(p) << R"({"models": [{"lead_h": 18, "variable": "u", "r0": )" << r0_u
                     << R"(, "z_m": 1500}, {"lead_h": 18, "variable": "v", "r0": 1.0, "z_m": 1500},
       {"lead_h": 18, "variable": "t", "r0": 0.0, "z_m": 1000}, {"lead_h": 18, "variable": "p", "r0": 0.0, "z_m": 3000}]})";
    return p;
}

}  // namespace

TEST(CliDisperse, WindOnlySigmaMatchesTheClosedFormAndFilesAreWritten) {
    const auto dir = temp_dir("cli-disperse");
    const auto traj = write_trajectory(dir, 30000, true);
    const auto models = write_models(dir, 4.0);
    const auto r =
        run_bdisp("disperse --method eq10 --trajectory '" + traj.string() + "' --models '" + models.string() +
                  "' --lead 18 --gas-mass-error 0 --altitudes 10000,30000 --out '" + (dir / "out").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("float"), std::string::npos) << "the cut at float is reported: " << r.err;
    for (const char* f :
         {"sigma.csv", "summary.json", "dispersion.geojson", "dispersion.kml", "sigma.png", "dispersion.png"})
        EXPECT_TRUE(fs::exists(dir / "out" / f)) << f;
    const auto summary = nlohmann::json::parse(slurp(dir / "out" / "summary.json"));
    ASSERT_EQ(summary["rows"].size(), 2u);
    // sigma_E^2 = (R0/Vz^2) (2 Z H - 2 Z^2 (1 - exp(-H/Z))) at H = 30 km, Vz = 5, Z = 1500, R0 = 4.
    const double h = 30000, zl = 1500;
    const double expected = std::sqrt(4.0 / 25.0 * (2 * zl * h - 2 * zl * zl * (1 - std::exp(-h / zl))));
    EXPECT_NEAR(summary["rows"][1]["sigma_east_m"].get<double>() / expected, 1.0, 1e-4);
    EXPECT_NEAR(summary["rows"][1]["sigma_north_m"].get<double>() / (expected / 2.0), 1.0, 1e-4);
    // k for P = 0.997 and the ellipse's semi-major axis k sigma_E (east drift: no cross term).
    const double k = std::sqrt(-2.0 * std::log(1.0 - 0.997));
    EXPECT_NEAR(summary["k"].get<double>(), k, 1e-12);
    EXPECT_NEAR(summary["rows"][1]["ellipse"]["semi_major_m"].get<double>(), k * expected, 1e-3 * expected);
    const auto geo = nlohmann::json::parse(slurp(dir / "out" / "dispersion.geojson"));
    EXPECT_EQ(geo["features"][0]["geometry"]["type"], "LineString");
    EXPECT_EQ(geo["features"][1]["geometry"]["type"], "Polygon");
    EXPECT_EQ(slurp(dir / "out" / "sigma.png").substr(1, 3), "PNG");
}

TEST(CliDisperse, BadInputsAreClearErrors) {
    const auto dir = temp_dir("cli-disperse-bad");
    const auto traj = write_trajectory(dir, 5000, false);
    const auto models = write_models(dir, 4.0);
    const std::string base = "disperse --method eq10 --trajectory '" + traj.string() + "' --models '" +
                             models.string() + "' --out '" + (dir / "o").string() + "'";
    auto p = run_bdisp(base + " --lead 18 --probability 1.5");
    EXPECT_EQ(p.exit_code, 2) << p.err;
    EXPECT_NE(p.err.find("--probability"), std::string::npos) << p.err;
    auto lead = run_bdisp(base + " --lead 30");
    EXPECT_EQ(lead.exit_code, 1) << lead.err;
    EXPECT_NE(lead.err.find("lead 30"), std::string::npos) << lead.err;
    auto alt = run_bdisp(base + " --lead 18 --altitudes 20000");
    EXPECT_EQ(alt.exit_code, 1);
    EXPECT_NE(alt.err.find("outside the ascent"), std::string::npos) << alt.err;
    std::ofstream(dir / "short.csv") << "time_s,altitude_m\n0,0\n10,50\n";
    auto cols = run_bdisp("disperse --method eq10 --trajectory '" + (dir / "short.csv").string() + "' --models '" +
                          models.string() + "' --lead 18 --out '" + (dir / "o2").string() + "'");
    EXPECT_EQ(cols.exit_code, 1);
    EXPECT_NE(cols.err.find("v_east_m_s"), std::string::npos) << cols.err;
    EXPECT_EQ(run_bdisp("disperse --help").exit_code, 0);
    // LinCov (the default) flies the balloon: a bare trajectory goes with --method eq10.
    const std::string lincov =
        "disperse --models '" + models.string() + "' --lead 18 --out '" + (dir / "o3").string() + "'";
    auto bare = run_bdisp(lincov + " --trajectory '" + traj.string() + "'");
    EXPECT_EQ(bare.exit_code, 2);
    EXPECT_NE(bare.err.find("bdisp disperse: --trajectory goes with --method eq10"), std::string::npos) << bare.err;
    auto none = run_bdisp(lincov);
    EXPECT_EQ(none.exit_code, 2);
    EXPECT_NE(none.err.find("needs --balloon and --launch"), std::string::npos) << none.err;
}

TEST(CliDisperse, ABareTrajectoryTakesItsSensitivitiesFromTheBalloon) {
    const auto dir = temp_dir("cli-disperse-bare");
    const fs::path traj = dir / "bare.csv";
    {
        std::ofstream out(traj);
        out << "time_s,altitude_m,lat_deg,lon_deg,v_east_m_s,v_north_m_s,v_up_m_s,t_air_k,p_air_pa\n";
        for (int i = 0; i <= 200; ++i) {
            const double z = 100.0 * i, t = z < 11000 ? 288.15 - 0.0065 * z : 216.65;
            out << 20.0 * i << "," << z << ",39.93," << 9.70 + 0.0019 * i << ",15,2,5," << t << ","
                << 101325 * std::exp(-z / 7400) << "\n";
        }
    }
    const auto models = write_models(dir, 4.0);
    const std::string src = BDISP_SOURCE_DIR;
    const auto ok = run_bdisp("disperse --method eq10 --trajectory '" + traj.string() + "' --models '" +
                              models.string() + "' --lead 18 --balloon '" + src +
                              "/samples/balloon-dtft1.json' --no-plots --out '" + (dir / "o").string() + "'");
    ASSERT_EQ(ok.exit_code, 0) << ok.err;
    EXPECT_NE(ok.err.find("analytic Eqs. (11-14)"), std::string::npos) << ok.err;
    const auto summary = nlohmann::json::parse(slurp(dir / "o" / "summary.json"));
    EXPECT_GT(summary["rows"][0]["contributions_east_m"]["gas_mass"].get<double>(), 0.0);  // 792 kg from the balloon
    const auto bad = run_bdisp("disperse --method eq10 --trajectory '" + traj.string() + "' --models '" +
                               models.string() + "' --lead 18 --gas-mass-kg 792 --out '" + (dir / "p").string() + "'");
    EXPECT_EQ(bad.exit_code, 1);
    EXPECT_NE(bad.err.find("--balloon"), std::string::npos) << bad.err;
}

namespace {

// Error models like write_models' with the "site" bdisp synth writes into truth.json.
fs::path write_models_of_site(const fs::path& dir, const std::string& name, double lat_deg, double lon_deg) {
    const fs::path p = dir / name;
    std::ofstream(p) << R"({"site": {"lat_deg": )" << lat_deg << R"(, "lon_deg": )" << lon_deg << R"(},
       "models": [{"lead_h": 18, "variable": "u", "r0": 4.0, "z_m": 1500}, {"lead_h": 18, "variable": "v", "r0": 1.0, "z_m": 1500},
       {"lead_h": 18, "variable": "t", "r0": 0.0, "z_m": 1000}, {"lead_h": 18, "variable": "p", "r0": 0.0, "z_m": 3000}]})";
    return p;
}

// Every [lon, lat, ...] position of a GeoJSON geometry.
void positions(const nlohmann::json& c, std::vector<std::pair<double, double>>& out) {
    if (!c.is_array()) return;
    if (!c.empty() && c[0].is_number()) {
        out.emplace_back(c[0].get<double>(), c[1].get<double>());
        return;
    }
    for (const auto& x : c) positions(x, out);
}

}  // namespace

// a launch at 34S 179.5W drifting west across the antimeridian, with the error models of
// Arbatax (39.93N 9.70E). disperse warns with the distance and the threshold; its GeoJSON is cut at
// the antimeridian (RFC 7946 section 3.1.9) with every longitude in [-180, 180], and so is its KML.
TEST(CliDisperse, AFarLaunchAcrossTheAntimeridianWarnsAndCutsItsGeometry) {
    const auto dir = temp_dir("cli-disperse-far");
    const fs::path traj = dir / "pacific.csv";
    {
        std::ofstream out(traj);
        out << "time_s,altitude_m,lat_deg,lon_deg,v_east_m_s,v_north_m_s,v_up_m_s,t_air_k,p_air_pa,gas_mass_kg,dvz_dp,"
               "dvz_dt,dvz_dm\n";
        // 8.5 m/s west (0.00092 degrees of longitude per 10 s at 34S): -179.5 to -180.052 at 30 km.
        for (int i = 0; i <= 600; ++i)
            out << 10.0 * i << "," << 50.0 * i << ",-34," << -179.5 - 0.00092 * i
                << ",-8.5,0,5,250,20000,792,-4e-5,0.01,0.002\n";
    }
    const double site_lat = 39.93, site_lon = 9.70, lat = -34.0, lon = -179.5;
    const auto arbatax = write_models_of_site(dir, "arbatax.json", site_lat, site_lon);
    const std::string args =
        "disperse --method eq10 --trajectory '" + traj.string() + "' --lead 18 --altitudes 30000 --no-plots";
    const auto r = run_bdisp(args + " --models '" + arbatax.string() + "' --out '" + (dir / "out").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto w = r.err.find("disperse: warning: the launch at 34.0000S 179.5000W is ");
    ASSERT_NE(w, std::string::npos) << r.err;
    EXPECT_NE(r.err.find("km from the site of " + arbatax.string() +
                         " (39.9300N 9.7000E), where the error models were "
                         "measured (more than 500 km)"),
              std::string::npos)
        << r.err;
    // The distance, against the spherical law of cosines on the same 6371.0088 km sphere.
    const double d2r = M_PI / 180.0;
    const double cos_c = std::sin(lat * d2r) * std::sin(site_lat * d2r) +
                         std::cos(lat * d2r) * std::cos(site_lat * d2r) * std::cos((site_lon - lon) * d2r);
    const double expected_km = 6371.0088 * std::acos(cos_c);
    const double said_km =
        std::stod(r.err.substr(w + std::string("disperse: warning: the launch at 34.0000S 179.5000W is ").size()));
    EXPECT_NEAR(said_km, expected_km, 1.0) << r.err;

    const auto geo = nlohmann::json::parse(slurp(dir / "out" / "dispersion.geojson"));
    std::vector<std::pair<double, double>> all;
    for (const auto& f : geo["features"]) positions(f["geometry"]["coordinates"], all);
    ASSERT_FALSE(all.empty());
    for (const auto& [x, y] : all) {
        EXPECT_GE(x, -180.0) << y;
        EXPECT_LE(x, 180.0) << y;
    }
    // The track: west from -179.5 to the antimeridian, then on from 180 to 179.948.
    const auto& track = geo["features"][0]["geometry"];
    ASSERT_EQ(track["type"], "MultiLineString");
    ASSERT_EQ(track["coordinates"].size(), 2u);
    EXPECT_DOUBLE_EQ(track["coordinates"][0].back()[0].get<double>(), -180.0);
    EXPECT_DOUBLE_EQ(track["coordinates"][1].front()[0].get<double>(), 180.0);
    EXPECT_NEAR(track["coordinates"][1].back()[0].get<double>(), 180.0 - 0.052, 1e-9);
    // The ellipse at 30 km (centre 180.052W, semi-major 12.6 km east-west = 0.137 degrees)
    // straddles it: two closed rings, one on each side.
    const auto& ellipse = geo["features"][1]["geometry"];
    ASSERT_EQ(ellipse["type"], "MultiPolygon") << ellipse.dump();
    ASSERT_EQ(ellipse["coordinates"].size(), 2u);
    int west = 0, east = 0;
    for (const auto& poly : ellipse["coordinates"]) {
        const auto& ring = poly[0];
        EXPECT_EQ(ring.front(), ring.back());
        double lo = 1e9, hi = -1e9;
        for (const auto& p : ring) lo = std::min(lo, p[0].get<double>()), hi = std::max(hi, p[0].get<double>());
        if (lo >= -180.0 && hi <= -179.0) ++east;  // -180 .. -179.915, east of the line
        if (lo >= 179.0 && hi <= 180.0) ++west;    // 179.811 .. 180
    }
    EXPECT_EQ(west, 1);
    EXPECT_EQ(east, 1);
    const std::string kml = slurp(dir / "out" / "dispersion.kml");
    EXPECT_NE(kml.find("<MultiGeometry>"), std::string::npos);
    EXPECT_EQ(kml.find("-180.0000001"), std::string::npos);
    for (std::size_t at = kml.find("-180."); at != std::string::npos; at = kml.find("-180.", at + 1))
        EXPECT_EQ(kml.substr(at, 12), "-180.0000000") << "no longitude west of -180";

    // Models of a site near the launch, or without a site: no warning.
    const auto here = write_models_of_site(dir, "here.json", -34.5, 179.0);
    const auto near = run_bdisp(args + " --models '" + here.string() + "' --out '" + (dir / "near").string() + "'");
    EXPECT_EQ(near.exit_code, 0) << near.err;
    EXPECT_EQ(near.err.find("warning"), std::string::npos) << near.err;
    const auto none =
        run_bdisp(args + " --models '" + write_models(dir, 4.0).string() + "' --out '" + (dir / "none").string() + "'");
    EXPECT_EQ(none.exit_code, 0) << none.err;
    EXPECT_EQ(none.err.find("warning"), std::string::npos) << none.err;
}
