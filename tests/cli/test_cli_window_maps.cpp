// bdisp window's maps (window.geojson, window.kml, window.png) draw the ellipse whose P(target) the window
// reports: the gas-mass mixture's, centred at its mean, beside LinCov's single Gaussian at the nominal point;
// checked against window.json's numbers with the ellipse equation and WGS84 metres per degree written out here.

#include "tests/support/cli.hpp"
#include "tests/support/target_square.hpp"
#include "tests/support/window_archive.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

using bdisp::test::run_bdisp;
using bdisp::test::slurp;
using bdisp::test::temp_dir;
namespace fs = std::filesystem;

namespace {

// WGS84 (NIMA TR8350.2): a = 6378137 m, f = 1/298.257223563.
constexpr double wgs84_a_m = 6378137.0;
constexpr double wgs84_f = 1.0 / 298.257223563;
constexpr double deg = M_PI / 180.0;  // radians per degree

// Metres per degree of latitude and of longitude at `lat_deg`, `altitude_m` above the ellipsoid: the meridional
// radius M = a (1 - e²) / (1 - e² sin²φ)^(3/2) and the radius of the parallel N cos φ, N = a / (1 - e² sin²φ)^(1/2),
// each plus the altitude (the tangent plane of the east/north offsets, docs/planning.md).
struct MetresPerDegree {
    double lat_m = 0.0, lon_m = 0.0;
};
MetresPerDegree metres_per_degree(double lat_deg, double altitude_m) {
    const double e2 = wgs84_f * (2.0 - wgs84_f), s = std::sin(lat_deg * deg);
    const double w = 1.0 - e2 * s * s;
    const double m = wgs84_a_m * (1.0 - e2) / (w * std::sqrt(w)), n = wgs84_a_m / std::sqrt(w);
    return {(m + altitude_m) * deg, (n + altitude_m) * std::cos(lat_deg * deg) * deg};
}

// The features of `geo` whose properties have ellipse_kind `kind`, launch_utc `launch` and event `event`.
std::vector<nlohmann::json> ellipses_of(const nlohmann::json& geo, const std::string& kind, const std::string& launch,
                                        const std::string& event) {
    std::vector<nlohmann::json> out;
    for (const auto& f : geo["features"]) {
        const auto& p = f["properties"];
        if (p.value("ellipse_kind", "") == kind && p.value("launch_utc", "") == launch && p.value("event", "") == event)
            out.push_back(f);
    }
    return out;
}

// The largest |(along/a)² + (across/b)² - 1| over the distinct vertices of `polygon` (a GeoJSON Polygon whose ring
// is closed), the ellipse of semi-axes a, b whose major axis points `azimuth_deg` clockwise from north, centred at
// (centre_lat, centre_lon); east/north offsets with the metres per degree `k` (of the nominal point).
double worst_ellipse_residual(const nlohmann::json& polygon, double centre_lat, double centre_lon,
                              const MetresPerDegree& k, double a_m, double b_m, double azimuth_deg) {
    const auto& ring = polygon["geometry"]["coordinates"][0];
    const double az = azimuth_deg * deg;
    double worst = 0.0;
    for (std::size_t i = 0; i + 1 < ring.size(); ++i) {
        const double east = (ring[i][0].get<double>() - centre_lon) * k.lon_m;
        const double north = (ring[i][1].get<double>() - centre_lat) * k.lat_m;
        // Along the major axis (unit vector (sin az, cos az) in east, north) and across it ((cos az, -sin az)).
        const double along = east * std::sin(az) + north * std::cos(az);
        const double across = east * std::cos(az) - north * std::sin(az);
        worst = std::max(worst, std::abs(along * along / (a_m * a_m) + across * across / (b_m * b_m) - 1.0));
    }
    return worst;
}

// The mean of the distinct vertices of `polygon` (lon, lat): for an ellipse drawn at equal steps of the
// parameter, its centre.
std::pair<double, double> vertex_mean(const nlohmann::json& polygon) {
    const auto& ring = polygon["geometry"]["coordinates"][0];
    double lon = 0.0, lat = 0.0;
    const std::size_t n = ring.size() - 1;
    for (std::size_t i = 0; i < n; ++i) lon += ring[i][0].get<double>(), lat += ring[i][1].get<double>();
    return {lon / static_cast<double>(n), lat / static_cast<double>(n)};
}

std::size_t count_of(const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
    return n;
}

bool is_png(const fs::path& p) { return slurp(p).rfind("\x89PNG\r\n\x1a\n", 0) == 0; }

// Every polygon of window.geojson is in window.kml, and as many of each ellipse kind.
void expect_kml_matches(const fs::path& out, const nlohmann::json& geo) {
    const std::string kml = slurp(out / "window.kml");
    std::size_t polygons = 0, mixtures = 0, gaussians = 0;
    for (const auto& f : geo["features"]) {
        if (f["geometry"]["type"] != "Polygon") continue;
        ++polygons;
        const std::string kind = f["properties"].value("ellipse_kind", "");
        mixtures += kind == "gas-mass mixture" ? 1 : 0;
        gaussians += kind == "single Gaussian (LinCov)" ? 1 : 0;
    }
    EXPECT_EQ(count_of(kml, "<Polygon>"), polygons);
    EXPECT_EQ(count_of(kml, "<name>gas-mass mixture ellipse "), mixtures);
    EXPECT_EQ(count_of(kml, "<name>single Gaussian (LinCov) ellipse "), gaussians);
}

// Checks window.json's rows against window.geojson's ellipses: each row's LinCov polygon about the nominal point,
// and its mixture polygon about the mixture mean; `n_mixture` gets the rows that have a mixture.
void expect_maps_match_json(const fs::path& out, std::size_t& n_mixture) {
    const auto rows = nlohmann::json::parse(slurp(out / "window.json"))["launches"];
    const auto geo = nlohmann::json::parse(slurp(out / "window.geojson"));
    n_mixture = 0;
    for (const auto& w : rows) {
        const std::string launch = w["launch_utc"], event = w["event"];
        const double lat = w["lat_deg"], lon = w["lon_deg"], alt = w["altitude_m"];
        const MetresPerDegree k = metres_per_degree(lat, alt);
        const auto lincov = ellipses_of(geo, "single Gaussian (LinCov)", launch, event);
        ASSERT_EQ(lincov.size(), 1u) << launch << " " << event;
        const auto& e = w["ellipse"];
        EXPECT_LT(
            worst_ellipse_residual(lincov[0], lat, lon, k, e["semi_major_m"], e["semi_minor_m"], e["azimuth_deg"]),
            1e-6)
            << launch << " " << event;
        const auto mixture = ellipses_of(geo, "gas-mass mixture", launch, event);
        if (!w.contains("gas_mass_mixture")) {
            EXPECT_TRUE(mixture.empty()) << launch << " " << event;
            if (w.contains("p_target")) {
                EXPECT_EQ(lincov[0]["properties"]["p_target"], w["p_target"]);
            }
            continue;
        }
        ++n_mixture;
        ASSERT_EQ(mixture.size(), 1u) << launch << " " << event;
        const auto& m = w["gas_mass_mixture"];
        const auto& p = mixture[0]["properties"];
        // The polygon is the ellipse of window.json's mixture about its centre ...
        const double a = m["ellipse"]["semi_major_m"], b = m["ellipse"]["semi_minor_m"],
                     az = m["ellipse"]["azimuth_deg"];
        EXPECT_LT(worst_ellipse_residual(mixture[0], m["centre_lat_deg"], m["centre_lon_deg"], k, a, b, az), 1e-6)
            << launch << " " << event;
        // ... whose centre is the nominal point moved by the mixture's mean offset (m), not the nominal point.
        const double mean_east = m["mean_east_m"], mean_north = m["mean_north_m"];
        const auto [c_lon, c_lat] = vertex_mean(mixture[0]);
        EXPECT_NEAR((c_lon - lon) * k.lon_m, mean_east, 1e-6 * a) << launch << " " << event;
        EXPECT_NEAR((c_lat - lat) * k.lat_m, mean_north, 1e-6 * a) << launch << " " << event;
        EXPECT_GT(std::hypot(mean_east, mean_north), 1.0) << "the mixture mean is at the nominal point: no test";
        EXPECT_EQ(p["semi_major_m"], m["ellipse"]["semi_major_m"]);
        EXPECT_EQ(p["semi_minor_m"], m["ellipse"]["semi_minor_m"]);
        EXPECT_EQ(p["azimuth_deg"], m["ellipse"]["azimuth_deg"]);
        // The mixture's polygon carries the row's (default) P(target), the LinCov one the single Gaussian's.
        if (w.contains("p_target")) {
            EXPECT_EQ(w["p_target_method"], "mixture");
            EXPECT_EQ(p["p_target"], w["p_target"]);
            EXPECT_FALSE(lincov[0]["properties"].contains("p_target"));
            EXPECT_EQ(lincov[0]["properties"]["p_target_gaussian"], w["p_target_gaussian"]);
        }
    }
    expect_kml_matches(out, geo);
}

std::string window_flags(const fs::path& out, const std::string& extra) {
    return "window " + bdisp::test::window_archive_flags() + " " + extra + " --out '" + out.string() + "'";
}

}  // namespace

// Drops at 25 km of two launches with a target: each row's mixture polygon is the mixture of window.json about
// its mean; window.png's map says it draws the mixture's ellipses.
TEST(CliWindowMaps, DropMapsDrawTheMixtureEllipseAboutItsMeanBesideTheLinCovOne) {
    const auto dir = temp_dir("cli-window-maps-drop");
    fs::create_directories(dir / "scripts");
    const fs::path target = bdisp::test::write_target_square(dir, "target.geojson", 39.93, 9.70, 1.0, 1.3);
    const auto r = run_bdisp(window_flags(dir / "w",
                                          "--from 2007-02-21T06:00Z --to 2007-02-21T18:00Z --every 12h "
                                          "--drop-altitude-m 25000 --target '" +
                                              target.string() + "'"),
                             "BDISP_GNUPLOT_SCRIPTS='" + (dir / "scripts").string() + "' ");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::size_t n_mixture = 0;
    ASSERT_NO_FATAL_FAILURE(expect_maps_match_json(dir / "w", n_mixture));
    EXPECT_EQ(n_mixture, 2u);
    EXPECT_TRUE(is_png(dir / "w" / "window.png"));
    const std::string script = slurp(dir / "scripts" / "window.png.gp");
    EXPECT_NE(script.find("ellipses (gas-mass mixture)"), std::string::npos) << script.substr(0, 2000);
    EXPECT_EQ(script.find("ellipses (single Gaussian, LinCov)"), std::string::npos);
}

// Float rows: the mixture carried through the float, drawn about its mean at every hour.
TEST(CliWindowMaps, FloatMapsDrawTheMixtureCarriedThroughTheFloat) {
    const auto dir = temp_dir("cli-window-maps-float");
    const auto r = run_bdisp(window_flags(dir / "f",
                                          "--from 2007-02-21T06:00Z --to 2007-02-21T06:00Z --float-hours 2 "
                                          "--float-tau-h 36 --no-plots"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::size_t n_mixture = 0;
    ASSERT_NO_FATAL_FAILURE(expect_maps_match_json(dir / "f", n_mixture));
    EXPECT_EQ(n_mixture, 2u);
}

// Without the mixture (--gas-mass-nodes 0) a row has LinCov's ellipse alone, on the map and in the files.
TEST(CliWindowMaps, WithoutTheMixtureOnlyTheLinCovEllipseIsDrawn) {
    const auto dir = temp_dir("cli-window-maps-none");
    fs::create_directories(dir / "scripts");
    const auto r = run_bdisp(
        window_flags(dir / "n",
                     "--from 2007-02-21T18:00Z --to 2007-02-21T18:00Z --drop-altitude-m 25000 --gas-mass-nodes 0"),
        "BDISP_GNUPLOT_SCRIPTS='" + (dir / "scripts").string() + "' ");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::size_t n_mixture = 0;
    ASSERT_NO_FATAL_FAILURE(expect_maps_match_json(dir / "n", n_mixture));
    EXPECT_EQ(n_mixture, 0u);
    const auto geo = nlohmann::json::parse(slurp(dir / "n" / "window.geojson"));
    EXPECT_EQ(ellipses_of(geo, "single Gaussian (LinCov)", "2007-02-21T18:00:00Z", "drop").size(), 1u);
    EXPECT_TRUE(is_png(dir / "n" / "window.png"));
    const std::string script = slurp(dir / "scripts" / "window.png.gp");
    EXPECT_NE(script.find("ellipses (single Gaussian, LinCov)"), std::string::npos) << script.substr(0, 2000);
    EXPECT_EQ(script.find("ellipses (gas-mass mixture)"), std::string::npos);
}
