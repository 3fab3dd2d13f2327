// The demo scenario end to end (synth -> ingest -> stats -> predict -> disperse -> montecarlo) and
// the Monte Carlo criteria of docs/dispersion.md on it; then --covariance empirical on the demo's catalog.
// A few minutes: labelled `slow` (left out of the sanitizer pass).

#include "tests/support/cli.hpp"
#include "tests/support/gas_mass_expectation.hpp"
#include "tests/support/shared_folder.hpp"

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

// The demo runs once for every test process of the build (tests/support/shared_folder.hpp; ctest runs
// each test in a process of its own); both tests read its folder and write into their own.
class CliDemo : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        const std::string args = "demo --runs 1000";
        const fs::path shared = bdisp::test::shared_folder("cli-demo", args, [&](const fs::path& d) {
            const auto r = run_bdisp(args + " --out '" + (d / "out").string() + "'");
            std::ofstream(d / "stdout.txt") << r.out;
            std::ofstream(d / "stderr.txt") << r.err;
            EXPECT_EQ(r.exit_code, 0) << r.err;
            return r.exit_code == 0;
        });
        s_dir = new fs::path(shared / "out");
        s_run = new bdisp::test::CliResult{0, bdisp::test::slurp(shared / "stdout.txt"),
                                           bdisp::test::slurp(shared / "stderr.txt")};
    }
    static void TearDownTestSuite() {
        delete s_dir;
        delete s_run;
    }
    static fs::path* s_dir;
    static bdisp::test::CliResult* s_run;
};
fs::path* CliDemo::s_dir = nullptr;  // the demo's folder: read only
bdisp::test::CliResult* CliDemo::s_run = nullptr;

TEST_F(CliDemo, MonteCarloOnTheDemoScenarioConfirmsTheAnalyticEllipse) {
    const fs::path& dir = *s_dir;
    const fs::path work = temp_dir("cli-demo-eq10");
    const auto& r = *s_run;
    // stderr is a file and no --progress was given: no progress line is drawn (tools/progress.hpp).
    EXPECT_EQ(r.err.find('\r'), std::string::npos);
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
    for (const char* f :
         {"disperse/sigma.csv", "disperse/summary.json", "disperse/dispersion.geojson", "disperse/dispersion.kml",
          "disperse/sigma.png", "disperse/dispersion.png", "montecarlo/points.csv", "montecarlo/montecarlo.png",
          "trajectory.csv", "catalog.sqlite", "report.html"})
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
                                (work / "eq10").string() + "'");
    ASSERT_EQ(eq10.exit_code, 0) << eq10.err;
    const auto eq10_30 = read_json(work / "eq10" / "summary.json")["rows"][0];

    // The catalog's empirical covariance C(z1, z2) through Eq. (10)'s general quadrature (the
    // working path of --covariance empirical): the same data as the exponential fit, so sigma at
    // 30 km agrees with Eq. (10) on the fit within the fit's misfit (30%).
    const auto emp = run_bdisp("disperse --db '" + (dir / "catalog.sqlite").string() +
                               "' --site arbatax --lead 18 --method eq10 --covariance empirical --trajectory '" +
                               (dir / "trajectory.csv").string() + "' --altitudes 29500 --no-plots --out '" +
                               (work / "empirical").string() + "'");
    ASSERT_EQ(emp.exit_code, 0) << emp.err;
    const auto fit = read_json(dir / "disperse" / "summary.json");
    const auto em = read_json(work / "empirical" / "summary.json");
    ASSERT_EQ(fit["rows"][2]["altitude_m"], 29500.0);
    const auto& fit30 = eq10_30;
    EXPECT_NEAR(em["rows"][0]["sigma_east_m"].get<double>() / fit30["sigma_east_m"].get<double>(), 1.0, 0.3);
    EXPECT_NEAR(em["rows"][0]["sigma_north_m"].get<double>() / fit30["sigma_north_m"].get<double>(), 1.0, 0.3);

    const std::string example = (fs::path(BDISP_BINARY).parent_path() / "example_dispersion").string();
    FILE* pipe = ::popen(("'" + example + "' '" + (dir / "catalog.sqlite").string() + "' arbatax 18 '" +
                          (dir / "trajectory.csv").string() + "' 29500")
                             .c_str(),
                         "r");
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
                                (work / "x").string() + "'");
    EXPECT_EQ(lead.exit_code, 1);
    EXPECT_NE(lead.err.find("18"), std::string::npos) << lead.err;
}

// The LinCov acceptance (docs/dispersion.md) on the demo scenario: what `bdisp demo` runs (the synth archive's 18 h
// forecast of the 2007-02-23 12 UTC run on its lattice, the catalog's fitted models and u-v
// correlation, launch 2007-02-24 06 UTC, before sunrise), Monte Carlo with 1000 runs (the demo's
// seed 1) and default flags against LinCov at every 5 km from 5 km to the top of the linearised
// ascent (29.5 km, as the demo). Measured 2026-12-20 (docs/dispersion.md, "The demo scenario"): the
// E-N correlation within 0.03 and sigma_N within 1.1% of LinCov's, every run reaching every altitude;
// but, as at night, the gas-mass error is not linear (the drift convex in it), so the sample's
// sigma_E is 0.5-1.7% over LinCov's and the ellipse holds 99.39-99.55% in expectation, and seed 1
// lands 1.3-1.9 SE further (sigma_E 1.033-1.055, 0.990 inside at 5 km; 4000 runs of seed 2:
// 1.021-1.027 and 0.9930-0.9955). The test asserts what is true: the issue's criteria for the
// correlation and sigma_N against LinCov and for the expectation with the gas mass exact against
// LinCov, and the Monte Carlo against that expectation (sigma within 5%, coverage within 3 binomial
// SE). Beside it, Eq. (10) with the paper's analytic sensitivities on the same nominal ascent
// against the same sample (the gap, printed for docs/dispersion.md).
TEST_F(CliDemo, LinCovMeetsTheIssueAcceptanceOnTheDemoScenario) {
    ASSERT_EQ(s_run->exit_code, 0) << s_run->err;
    const fs::path& dir = *s_dir;
    const fs::path work = temp_dir("cli-demo-lincov");
    const std::string src = BDISP_SOURCE_DIR;
    const std::string alts = "5000,10000,15000,20000,25000,29500";
    const std::string balloon = src + "/samples/balloon-dtft1.json";
    const std::string scenario = " --db '" + (dir / "catalog.sqlite").string() +
                                 "' --site arbatax --lead 18 --launch 2007-02-24T06:00Z --forecast '" +
                                 (dir / "archive" / "fc").string() + "' --base 2007-02-23T12:00Z";
    const auto mc =
        run_bdisp("montecarlo" + scenario + " --balloon '" + balloon + "' --runs 1000 --seed 1 --altitudes " + alts +
                  " --no-plots --no-progress --out '" + (work / "acceptance").string() + "'");
    ASSERT_EQ(mc.exit_code, 0) << mc.err;
    const auto j = read_json(work / "acceptance" / "coverage.json");
    EXPECT_EQ(j["method"], "lincov");
    ASSERT_EQ(j["rows"].size(), 6u);
    const bdisp::test::GasMassExpectation x =
        bdisp::test::expected_with_exact_gas_mass(work / "expectation", scenario, balloon, alts, j);
    ASSERT_EQ(x.inside_frac.size(), 6u);
    const auto traj = (work / "trajectory-analytic.csv").string();
    const auto p = run_bdisp("predict --balloon '" + balloon + "' --launch 2007-02-24T06:00Z --forecast '" +
                             (dir / "archive" / "fc").string() +
                             "' --base 2007-02-23T12:00Z --sensitivity analytic --out '" + traj + "'");
    ASSERT_EQ(p.exit_code, 0) << p.err;
    const auto d = run_bdisp("disperse --method eq10 --db '" + (dir / "catalog.sqlite").string() +
                             "' --site arbatax --lead 18 --trajectory '" + traj + "' --altitudes " + alts +
                             " --no-plots --out '" + (work / "eq10-analytic").string() + "'");
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const auto eq10 = read_json(work / "eq10-analytic" / "summary.json");
    const double se_nominal = std::sqrt(0.997 * 0.003 / 1000.0);
    for (std::size_t k = 0; k < 6; ++k) {
        const auto& row = j["rows"][k];
        const double h = row["altitude_m"].get<double>();
        const double s_e = row["analytic_sigma_east_m"].get<double>(),
                     s_n = row["analytic_sigma_north_m"].get<double>();
        EXPECT_EQ(row["n_runs"], 1000) << h;
        EXPECT_EQ(row["n_reached"], 1000) << h;
        // Against LinCov directly, where the gas mass does not bend the sample.
        EXPECT_NEAR(row["sigma_ratio_north"].get<double>(), 1.0, 0.05) << h << " m";
        EXPECT_NEAR(row["sample_correlation"].get<double>(), row["analytic_correlation"].get<double>(), 0.05)
            << h << " m";
        // The expectation with the gas mass exact meets the issue's criteria against LinCov.
        EXPECT_NEAR(x.inside_frac[k], 0.997, 3.0 * se_nominal) << h << " m";
        EXPECT_NEAR(x.rms_east_m[k] / s_e, 1.0, 0.05) << h << " m";
        EXPECT_NEAR(x.rms_north_m[k] / s_n, 1.0, 0.05) << h << " m";
        EXPECT_NEAR(x.correlation[k], row["analytic_correlation"].get<double>(), 0.05) << h << " m";
        // The Monte Carlo against that expectation.
        bdisp::test::expect_sample_matches_expectation(row, x, k, 1000);
        // The library's gas-mass mixture (the default beside LinCov): its ellipse holds P of the sample, and
        // it agrees with the test-side expectation.
        const bdisp::test::MixtureCheck c = bdisp::test::expect_sample_held_by_mixture(row, 0.997, x, k, 1000);
        std::printf(
            "demo %5.0f m: inside the mixture's ellipse %.3f (k %.3f); sample/mixture sigma E %.3f N %.3f; "
            "LinCov's holds %.4f of the mixture\n",
            h, c.inside_frac, c.k, c.sd_ratio_east, c.sd_ratio_north, c.lincov_probability);
        const double pe = x.inside_frac[k];
        const auto& e = eq10["rows"][k];
        std::printf(
            "demo %5.0f m: inside %.3f, expected %.4f; sample/LinCov sigma E %.3f N %.3f, expected %.3f %.3f; "
            "corr %+.3f/%+.3f; sample/Eq10-analytic E %.3f N %.3f\n",
            h, row["inside_frac"].get<double>(), pe, row["sigma_ratio_east"].get<double>(),
            row["sigma_ratio_north"].get<double>(), x.rms_east_m[k] / s_e, x.rms_north_m[k] / s_n,
            row["sample_correlation"].get<double>(), row["analytic_correlation"].get<double>(),
            row["sample_sigma_east_m"].get<double>() / e["sigma_east_m"].get<double>(),
            row["sample_sigma_north_m"].get<double>() / e["sigma_north_m"].get<double>());
    }
}
