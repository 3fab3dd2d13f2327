// Acceptance of bdisp window's float rows against the Monte Carlo through float (docs/planning.md, "Window
// against the Monte Carlo", float part): window's P(target) after 1 h and 3 h of float agrees with the fraction
// of `bdisp montecarlo --float-hours` runs (ascent AND float flown together, the float wind error started from
// each run's own ascent error at its float altitude) inside the same target, within 3 binomial standard errors.
// The slow build runs the three launches 06, 12 and 18 UTC with 6000 runs each (3 SE < 0.02 at P = 0.6); the
// default suite the 06 UTC launch with 400 runs.

#include "tests/support/cli.hpp"
#include "tests/support/target_square.hpp"
#include "tests/support/window_archive.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using bdisp::test::run_bdisp;
using bdisp::test::slurp;
using bdisp::test::temp_dir;
using bdisp::test::write_target_square;
namespace fs = std::filesystem;

namespace {

std::string common() { return bdisp::test::window_archive_flags(); }

// The float of the window 06..18 UTC every 6 h (3 h of float, tau 36 h), launches [first, last] of it.
nlohmann::json float_window(const fs::path& out, const std::string& extra) {
    const auto r = run_bdisp("window " + common() +
                             " --from 2007-02-21T06:00Z --to 2007-02-21T18:00Z --every 6h --float-hours 3 "
                             "--float-tau-h 36 --no-plots " +
                             extra + " --out '" + out.string() + "'");
    if (r.exit_code != 0) throw std::runtime_error("window failed: " + r.err);
    return nlohmann::json::parse(slurp(out / "window.json"))["launches"];
}

const nlohmann::json& row_of(const nlohmann::json& launches, const std::string& launch, const std::string& event) {
    for (const auto& l : launches)
        if (l["launch_utc"] == launch && l["event"] == event) return l;
    throw std::runtime_error("window.json has no " + event + " row of " + launch);
}

struct Box {
    double south, north, west, east;
    bool holds(double lat, double lon) const { return lat >= south && lat <= north && lon >= west && lon <= east; }
};

// points.csv's rows of one event: (lat, lon) per run.
std::vector<std::pair<double, double>> points_of(const fs::path& csv, const std::string& event) {
    std::ifstream in(csv);
    std::string line;
    std::getline(in, line);
    std::map<std::string, std::size_t> col;
    {
        std::stringstream h(line);
        std::string name;
        for (std::size_t i = 0; std::getline(h, name, ','); ++i) col[name] = i;
    }
    std::vector<std::pair<double, double>> out;
    while (std::getline(in, line)) {
        std::vector<std::string> f;
        std::stringstream s(line);
        std::string x;
        while (std::getline(s, x, ',')) f.push_back(x);
        if (f.at(col.at("event")) == event)
            out.emplace_back(std::stod(f[col.at("lat_deg")]), std::stod(f[col.at("lon_deg")]));
    }
    return out;
}

// For each launch: targets after 1 h and 3 h of float, squares of half-side 1.5 sigma_max centred 1 sigma_max east
// of the nominal (P about 0.6); window's P(target) of each against the Monte Carlo's fraction inside.
void check_float_rows(const std::vector<std::string>& launches, int runs, const std::string& label) {
    const auto dir = temp_dir("cli-window-float-mc-" + label);
    const nlohmann::json w = float_window(dir / "w", "");
    for (std::size_t i = 0; i < launches.size(); ++i) {
        const std::string& launch = launches[i];
        const std::map<std::string, std::string> events = {{"float+1h", "1"}, {"float+3h", "3"}};
        std::map<std::string, Box> boxes;
        std::map<std::string, fs::path> targets;
        std::map<std::string, double> p, p_gaussian;
        std::map<std::string, std::string> method;
        for (const auto& [event, tag] : events) {
            const auto& l = row_of(w, launch, event);
            const double lat = l["lat_deg"], lon = l["lon_deg"];
            const double s = bdisp::test::larger_semi_axis_m(l["sigma_east_m"], l["sigma_north_m"], l["correlation"]);
            const double m_lat = 111132.0, m_lon = 111320.0 * std::cos(lat * M_PI / 180.0);
            const double c_lon = lon + s / m_lon, h_lat = 1.5 * s / m_lat, h_lon = 1.5 * s / m_lon;
            targets[event] =
                write_target_square(dir, "t" + std::to_string(i) + "-" + tag + "h.geojson", lat, c_lon, h_lat, h_lon);
            boxes[event] = {lat - h_lat, lat + h_lat, c_lon - h_lon, c_lon + h_lon};
            const nlohmann::json wt =
                float_window(dir / ("w" + std::to_string(i) + tag), "--target '" + targets[event].string() + "'");
            const auto& lt = row_of(wt, launch, event);
            p[event] = lt["p_target"];
            p_gaussian[event] = lt["p_target_gaussian"];
            method[event] = lt["p_target_method"];
        }
        const auto& l1 = row_of(w, launch, "float+1h");
        const fs::path out = dir / ("mc" + std::to_string(i));
        // window decodes +-6 deg by default: the same area here, so that no run's float leaves it.
        const auto mc =
            run_bdisp("montecarlo " + common() + " --base " + l1["base_utc"].get<std::string>() + " --launch " +
                      launch + " --lead-h " + std::to_string(l1["models_lead_h"].get<double>()) + " --runs " +
                      std::to_string(runs) + " --seed " + std::to_string(11 + i) +
                      " --threads 2 --area-deg 6 --altitudes-m 25000 --float-hours 3 --float-tau-h 36 "
                      "--no-plots --target '" +
                      targets["float+1h"].string() + "' --out '" + out.string() + "'");
        ASSERT_EQ(mc.exit_code, 0) << mc.err;
        const auto j = nlohmann::json::parse(slurp(out / "coverage.json"));
        ASSERT_EQ(j["float_rows"].size(), 3u);
        for (const auto& [event, tag] : events) {
            const auto& row = j["float_rows"][std::stoi(tag) - 1];
            ASSERT_EQ(row["event"], event);
            // The same nominal float as window's (the same flight, drift and times).
            const auto& l = row_of(w, launch, event);
            EXPECT_NEAR(row["nominal_lat_deg"].get<double>(), l["lat_deg"].get<double>(), 1e-9) << launch << event;
            EXPECT_NEAR(row["nominal_lon_deg"].get<double>(), l["lon_deg"].get<double>(), 1e-9) << launch << event;
            EXPECT_EQ(row["n_failed"], 0) << launch << event;
            long inside = 0;
            for (const auto& [lat, lon] : points_of(out / "points.csv", event)) inside += boxes[event].holds(lat, lon);
            // montecarlo's analytic float rows are window's (one library function, model::float_dispersion).
            EXPECT_NEAR(row["analytic_sigma_east_m"].get<double>(), l["sigma_east_m"].get<double>(),
                        1e-9 * l["sigma_east_m"].get<double>())
                << launch << event;
            EXPECT_NEAR(row["analytic_sigma_north_m"].get<double>(), l["sigma_north_m"].get<double>(),
                        1e-9 * l["sigma_north_m"].get<double>())
                << launch << event;
            if (event == "float+1h") {
                EXPECT_EQ(row["target_n_inside"], inside) << launch;
                EXPECT_NEAR(row["target_probability"].get<double>(), p[event], 1e-6) << launch;
                EXPECT_NEAR(row["target_probability_gaussian"].get<double>(), p_gaussian[event], 1e-6) << launch;
                EXPECT_EQ(row["target_probability_method"], method[event]) << launch;
            }
            const double frac = static_cast<double>(inside) / runs;
            const double se = std::sqrt(p[event] * (1.0 - p[event]) / runs);
            EXPECT_NEAR(frac, p[event], 3.0 * se) << launch << " " << event;
            std::printf(
                "%s %s: window P(target) %.4f (%s; single Gaussian %.4f, %+.2f SE); Monte Carlo %ld/%d = %.4f (%+.2f "
                "SE, 3 SE = %.4f); sample/window sigma E %.3f N %.3f; sample mean E %+.0f m N %+.0f m; %d ascending\n",
                launch.c_str(), event.c_str(), p[event], method[event].c_str(), p_gaussian[event],
                (frac - p_gaussian[event]) / std::sqrt(p_gaussian[event] * (1.0 - p_gaussian[event]) / runs), inside,
                runs, frac, (frac - p[event]) / se, 3.0 * se,
                row["sample_sigma_east_m"].get<double>() / l["sigma_east_m"].get<double>(),
                row["sample_sigma_north_m"].get<double>() / l["sigma_north_m"].get<double>(),
                row["sample_mean_east_m"].get<double>(), row["sample_mean_north_m"].get<double>(),
                row["n_ascending"].get<int>());
        }
    }
}

}  // namespace

#ifdef BDISP_SLOW_TESTS
TEST(CliWindowFloatAcceptance, ThreeLaunchesFloatRowsAgreeWithTheMonteCarloThroughFloatWithinThreeBinomialSE) {
    check_float_rows({"2007-02-21T06:00:00Z", "2007-02-21T12:00:00Z", "2007-02-21T18:00:00Z"}, 6000, "slow");
}
#else
TEST(CliWindowFloat, FloatRowsAgreeWithFourHundredRunsThroughFloatWithinThreeBinomialSE) {
    check_float_rows({"2007-02-21T06:00:00Z"}, 400, "fast");
}
#endif
