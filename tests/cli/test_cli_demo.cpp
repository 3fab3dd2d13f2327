// The demo scenario end to end (synth -> ingest -> stats -> predict -> disperse -> montecarlo) and
// the Monte Carlo criteria of issue 6 on it; then --covariance empirical on the demo's catalog.
// A few minutes: labelled `slow` (left out of the sanitizer pass).

#include "tests/support/cli.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

using bdisp::test::run_bdisp;
using bdisp::test::temp_dir;
namespace fs = std::filesystem;

namespace {
nlohmann::json read_json(const fs::path& p) {
    std::ifstream in(p);
    return nlohmann::json::parse(in);
}
}  // namespace

TEST(CliDemo, MonteCarloOnTheDemoScenarioConfirmsTheAnalyticEllipse) {
    const auto dir = temp_dir("cli-demo") / "out";
    const auto r = run_bdisp("demo --out '" + dir.string() + "' --runs 1000");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("inside the covariance ellipse"), std::string::npos) << r.out;
    const auto cov = read_json(dir / "montecarlo" / "coverage.json");
    const auto& top = cov["rows"][0];
    EXPECT_EQ(top["altitude_m"], 29500.0);
    EXPECT_GE(top["n_runs"].get<int>(), 950);
    EXPECT_GE(top["inside_frac"].get<double>(), 0.99);
    EXPECT_NEAR(top["sigma_ratio_east"].get<double>(), 1.0, 0.10);
    EXPECT_NEAR(top["sigma_ratio_north"].get<double>(), 1.0, 0.10);
    EXPECT_NEAR(top["sample_correlation"].get<double>(), top["analytic_correlation"].get<double>(), 0.1);
    EXPECT_LT(top["inside_frac_wind_only"].get<double>(), top["inside_frac"].get<double>());
    for (const char* f : {"disperse/sigma.csv", "disperse/summary.json", "disperse/dispersion.geojson",
                          "disperse/dispersion.kml", "disperse/sigma.png", "disperse/dispersion.png",
                          "montecarlo/points.csv", "montecarlo/montecarlo.png", "trajectory.csv", "catalog.sqlite", "report.html"})
        EXPECT_TRUE(fs::exists(dir / f)) << f;
    // The report holds the Monte Carlo section and the catalog models' intervals.
    std::ifstream report(dir / "report.html");
    const std::string page((std::istreambuf_iterator<char>(report)), std::istreambuf_iterator<char>());
    EXPECT_NE(page.find("<h2>Monte Carlo check</h2>"), std::string::npos);
    EXPECT_NE(page.find("95% interval"), std::string::npos);

    // The library-API example (Eq. 10 on a trajectory) gives the same sigma as bdisp disperse
    // --method eq10 from the same inputs.
    const auto eq10 = run_bdisp("disperse --db '" + (dir / "catalog.sqlite").string() +
                                "' --site arbatax --lead 18 --method eq10 --cross-correlation 0 --trajectory '" +
                                (dir / "trajectory.csv").string() + "' --altitudes 29500 --no-plots --out '" +
                                (dir / "eq10").string() + "'");
    ASSERT_EQ(eq10.exit_code, 0) << eq10.err;
    const auto eq10_30 = read_json(dir / "eq10" / "summary.json")["rows"][0];

    // The catalog's empirical covariance C(z1, z2) through Eq. (10)'s general quadrature (the
    // working path of --covariance empirical): the same data as the exponential fit, so sigma at
    // 30 km agrees with Eq. (10) on the fit within the fit's misfit (30%).
    const auto emp = run_bdisp("disperse --db '" + (dir / "catalog.sqlite").string() +
                               "' --site arbatax --lead 18 --method eq10 --covariance empirical --trajectory '" +
                               (dir / "trajectory.csv").string() + "' --altitudes 29500 --no-plots --out '" +
                               (dir / "empirical").string() + "'");
    ASSERT_EQ(emp.exit_code, 0) << emp.err;
    const auto fit = read_json(dir / "disperse" / "summary.json");
    const auto em = read_json(dir / "empirical" / "summary.json");
    ASSERT_EQ(fit["rows"][2]["altitude_m"], 29500.0);
    const auto& fit30 = eq10_30;
    EXPECT_NEAR(em["rows"][0]["sigma_east_m"].get<double>() / fit30["sigma_east_m"].get<double>(), 1.0, 0.3);
    EXPECT_NEAR(em["rows"][0]["sigma_north_m"].get<double>() / fit30["sigma_north_m"].get<double>(), 1.0, 0.3);

    const std::string example = (fs::path(BDISP_BINARY).parent_path() / "example_dispersion").string();
    FILE* pipe = ::popen(("'" + example + "' '" + (dir / "catalog.sqlite").string() + "' arbatax 18 '" +
                          (dir / "trajectory.csv").string() + "' 29500").c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    char line[512] = {0};
    ASSERT_NE(std::fgets(line, sizeof line, pipe), nullptr);
    EXPECT_EQ(::pclose(pipe), 0);
    double alt = 0, se = 0, sn = 0;
    ASSERT_EQ(std::sscanf(line, "%lf m: sigma_E %lf m, sigma_N %lf m", &alt, &se, &sn), 3) << line;
    EXPECT_NEAR(se, eq10_30["sigma_east_m"].get<double>(), 0.1);
    EXPECT_NEAR(sn, eq10_30["sigma_north_m"].get<double>(), 0.1);

    // A lead the catalog lacks: a clear error naming the leads it has.
    const auto lead = run_bdisp("disperse --db '" + (dir / "catalog.sqlite").string() + "' --site arbatax --lead 42 " +
                                "--method eq10 --trajectory '" + (dir / "trajectory.csv").string() + "' --out '" +
                                (dir / "x").string() + "'");
    EXPECT_EQ(lead.exit_code, 1);
    EXPECT_NE(lead.err.find("18"), std::string::npos) << lead.err;
}
