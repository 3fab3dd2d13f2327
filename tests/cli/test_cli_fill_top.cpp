// --fill-top standard: a forecast whose top is below the float (an open-data level set, 50 hPa)
// flies to float with it and stops at its top without it (docs/model.md, section 3.2); the filled
// levels follow the blend's formulas, checked against an independent US Standard Atmosphere 1976.

#include "tests/support/cli.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using bdisp::test::run_bdisp;
using bdisp::test::temp_dir;

namespace {

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

/// US Standard Atmosphere 1976 below 51 km at geometric altitude z: (T K, p Pa), from its layer
/// table (NOAA 1976, Table 4), written here independently of bdisp.
std::array<double, 2> us76(double z_m) {
    constexpr double r_earth = 6356766.0, g0 = 9.80665, r_air = 287.05287;
    const double h = r_earth * z_m / (r_earth + z_m);
    struct Layer {
        double h_m, t_k, lapse_k_m, p_pa;
    };
    constexpr std::array<Layer, 5> layers{{{0, 288.15, -0.0065, 101325.0},
                                           {11000, 216.65, 0.0, 22632.06},
                                           {20000, 216.65, 0.001, 5474.889},
                                           {32000, 228.65, 0.0028, 868.0187},
                                           {47000, 270.65, 0.0, 110.9063}}};
    std::size_t i = 0;
    while (i + 1 < layers.size() && h >= layers[i + 1].h_m) ++i;
    const Layer& b = layers[i];
    const double t = b.t_k + b.lapse_k_m * (h - b.h_m);
    const double p = b.lapse_k_m == 0.0 ? b.p_pa * std::exp(-g0 * (h - b.h_m) / (r_air * b.t_k))
                                        : b.p_pa * std::pow(b.t_k / t, g0 / (r_air * b.lapse_k_m));
    return {t, p};
}

struct Row {
    double altitude_m, t_air_k, p_air_pa;
};

std::vector<Row> read_rows(const std::filesystem::path& csv) {
    std::ifstream in(csv);
    std::string line;
    std::getline(in, line);
    std::vector<std::string> names;
    std::stringstream hs(line);
    for (std::string c; std::getline(hs, c, ',');) names.push_back(c);
    const auto col = [&](const char* n) {
        return static_cast<std::size_t>(std::find(names.begin(), names.end(), n) - names.begin());
    };
    std::vector<Row> rows;
    while (std::getline(in, line)) {
        std::vector<std::string> f;
        std::stringstream ss(line);
        for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
        rows.push_back({std::stod(f[col("altitude_m")]), std::stod(f[col("t_air_k")]), std::stod(f[col("p_air_pa")])});
    }
    return rows;
}

const std::string balloon = "--balloon '" + std::string(BDISP_SOURCE_DIR) + "/samples/balloon-dtft1.json' ";

/// A synth archive of `days` days in `dir`/a on 13 levels 1000..50 hPa, as ECMWF open data: the top
/// near 20.6 km, the float near 30 km. The demo's area (0.5 degrees over 36..44 N, 3..17 E) holds
/// the default +-3 degrees around Arbatax.
bool write_truncated_archive(const std::filesystem::path& dir, int days) {
    return run_bdisp("synth --out " + q(dir / "a") + " --levels opendata --days " + std::to_string(days) +
                     " --steps-h 6,18 --bbox-deg 44/3/36/17 --grid-step-deg 0.5")
               .exit_code == 0;
}

}  // namespace

TEST(CliFillTop, ATruncatedForecastFliesToFloatWithFillTopAndIsRefusedWithout) {
    const auto dir = temp_dir("cli-fill-top");
    ASSERT_TRUE(write_truncated_archive(dir, 1));
    const std::string predict = "predict " + balloon + "--launch 2007-01-01T06:00Z --forecast " + q(dir / "a" / "fc") +
                                " --sensitivity none --area-deg 3 --out ";
    const auto refused = run_bdisp(predict + q(dir / "r.csv"));
    EXPECT_EQ(refused.exit_code, 1) << refused.err;
    EXPECT_NE(refused.err.find("the flight reached the top of the atmosphere given ("), std::string::npos)
        << refused.err;
    EXPECT_NE(refused.err.find("--fill-top standard continues it"), std::string::npos) << refused.err;
    const double top_m = read_rows(dir / "r.csv").back().altitude_m;
    EXPECT_GT(top_m, 19500.0);
    EXPECT_LT(top_m, 21500.0);

    const auto filled = run_bdisp(predict + q(dir / "f.csv") + " --fill-top standard");
    ASSERT_EQ(filled.exit_code, 0) << filled.err;
    EXPECT_NE(filled.err.find("--fill-top standard: the profiles stop at "), std::string::npos) << filled.err;
    EXPECT_NE(filled.err.find("reached float at "), std::string::npos) << filled.err;
    const auto rows = read_rows(dir / "f.csv");
    EXPECT_GT(rows.back().altitude_m, 28000.0);
    // Well below the top the two flights are the same flight.
    const auto below = read_rows(dir / "r.csv");
    for (std::size_t i = 0; i < below.size() && below[i].altitude_m < top_m - 1000.0; ++i) {
        EXPECT_DOUBLE_EQ(rows[i].altitude_m, below[i].altitude_m) << i;
        EXPECT_DOUBLE_EQ(rows[i].t_air_k, below[i].t_air_k) << i;
    }
    EXPECT_EQ(run_bdisp(predict + q(dir / "x.csv") + " --fill-top ussa").exit_code, 2);
}

// A profile of the standard atmosphere itself to 20 km, 5 K warmer than it and calm: continued
// above, T = T_std + 5 K e^(-(z - 20 km)/5 km) and p hydrostatic from the top.
TEST(CliFillTop, TheFilledLevelsFollowTheBlend) {
    const auto dir = temp_dir("cli-fill-top-blend");
    const auto csv = dir / "profile.csv";
    {
        std::ofstream out(csv);
        out << "altitude_m,pressure_pa,temperature_k,u_m_s,v_m_s\n";
        for (double z = 0; z <= 20000.0; z += 500.0) {
            const auto [t, p] = us76(z);
            out << z << ',' << p << ',' << t + 5.0 << ",0,0\n";
        }
    }
    const auto r = run_bdisp("predict " + balloon + "--launch 2007-01-01T06:00Z --profile " + q(csv) +
                             " --fill-top standard --sensitivity none --out " + q(dir / "t.csv"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    int n_checked = 0;
    // p above the top: ln p integrated with T_std + 5 e^(...) from the top's p (independently here,
    // by the midpoint rule in geopotential height every 10 m).
    const auto p_expected = [&](double z) {
        constexpr double r_earth = 6356766.0, g0 = 9.80665, r_air = 287.05287;
        double ln_p = std::log(us76(20000.0)[1]);
        const auto h = [&](double zz) { return r_earth * zz / (r_earth + zz); };
        for (double a = 20000.0; a < z - 1e-9; a += 10.0) {
            const double b = std::min(a + 10.0, z), m = 0.5 * (a + b);
            ln_p -= g0 * (h(b) - h(a)) / (r_air * (us76(m)[0] + 5.0 * std::exp(-(m - 20000.0) / 5000.0)));
        }
        return std::exp(ln_p);
    };
    for (const Row& row : read_rows(dir / "t.csv")) {
        if (row.altitude_m < 20500.0) continue;
        const double t = us76(row.altitude_m)[0] + 5.0 * std::exp(-(row.altitude_m - 20000.0) / 5000.0);
        // Levels every 500 m, linear in T between them: within 0.15 K of the curve (the largest gap at
        // the standard's lapse-rate change at 32 km geopotential).
        EXPECT_NEAR(row.t_air_k, t, 0.15) << row.altitude_m;
        EXPECT_NEAR(row.p_air_pa / p_expected(row.altitude_m), 1.0, 2e-4) << row.altitude_m;
        ++n_checked;
    }
    EXPECT_GT(n_checked, 100);
}

// The same truncated forecast through window, disperse and montecarlo: without --fill-top each
// names the top and the flag; with it, window's launch at 25 km equals disperse's by hand (the
// filled levels are the same in the sweep's own decode as in the atmosphere options'), and the
// Monte Carlo's runs reach 25 km.
TEST(CliFillTop, WindowDisperseAndMonteCarloFlyAboveATruncatedForecastWithFillTop) {
    const auto dir = temp_dir("cli-fill-top-window");
    ASSERT_TRUE(write_truncated_archive(dir, 2));
    const std::string models = " --models " + q(dir / "a" / "truth.json") + " ";
    const std::string fc = " --forecast " + q(dir / "a" / "fc") + " --area-deg 3 ";
    const std::string window = "window " + balloon + models + fc +
                               "--from 2007-01-02T06:00Z --to 2007-01-02T06:00Z --drop-altitude-m 25000 --no-plots ";
    const std::string named = "--fill-top standard continues it";

    const auto w0 = run_bdisp(window + "--out " + q(dir / "w0"));
    EXPECT_EQ(w0.exit_code, 1) << w0.err;
    EXPECT_NE(w0.err.find("altitude 25000 m is outside the ascent"), std::string::npos) << w0.err;
    EXPECT_NE(w0.err.find(named), std::string::npos) << w0.err;
    const auto w = run_bdisp(window + "--fill-top standard --format json --out " + q(dir / "w"));
    ASSERT_EQ(w.exit_code, 0) << w.err;
    EXPECT_NE(w.err.find("--fill-top standard: the profiles stop at "), std::string::npos) << w.err;
    const auto wj = nlohmann::json::parse(bdisp::test::slurp(dir / "w" / "window.json"));
    ASSERT_EQ(wj["launches"].size(), 1u);
    const auto& l = wj["launches"][0];
    EXPECT_NE(wj["atmosphere"].get<std::string>().find("--fill-top standard"), std::string::npos);

    const std::string disperse = "disperse " + balloon + models + fc + "--launch 2007-01-02T06:00Z --base " +
                                 l["base_utc"].get<std::string>() + " --altitudes-m 25000 --no-plots ";
    const auto d0 = run_bdisp(disperse + "--out " + q(dir / "d0"));
    EXPECT_NE(d0.err.find(named), std::string::npos) << d0.err;
    const auto d = run_bdisp(disperse + "--fill-top standard --out " + q(dir / "d"));
    ASSERT_EQ(d.exit_code, 0) << d.err;
    EXPECT_EQ(d.err.find(named), std::string::npos) << d.err;
    const auto row = nlohmann::json::parse(bdisp::test::slurp(dir / "d" / "summary.json"))["rows"][0];
    for (const char* k : {"sigma_east_m", "sigma_north_m"})
        EXPECT_NEAR(l[k].get<double>(), row[k].get<double>(), 1e-9 * row[k].get<double>()) << k;
    EXPECT_NEAR(l["lat_deg"].get<double>(), row["lat_deg"].get<double>(), 1e-9);
    EXPECT_NEAR(l["lon_deg"].get<double>(), row["lon_deg"].get<double>(), 1e-9);

    const std::string mc =
        "montecarlo " + balloon + models + fc + "--launch 2007-01-02T06:00Z --altitudes-m 25000 --runs 20 --no-plots ";
    const auto m0 = run_bdisp(mc + "--out " + q(dir / "m0"));
    EXPECT_EQ(m0.exit_code, 1) << m0.err;
    EXPECT_NE(m0.err.find(named), std::string::npos) << m0.err;
    const auto m = run_bdisp(mc + "--fill-top standard --format json --out " + q(dir / "m"));
    ASSERT_EQ(m.exit_code, 0) << m.err;
    const auto mj = nlohmann::json::parse(m.out);
    EXPECT_EQ(mj["runs"].get<int>(), 20) << m.out;
}
