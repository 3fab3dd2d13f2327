// bdisp montecarlo on the sample balloon: LinCov (the default) and the paper's Eq. (10) (with the east-north
// covariance, numeric sensitivities of the simulator) checked by 1000 re-simulated ascents.

#include "tests/support/cli.hpp"
#include "tests/support/gas_mass_expectation.hpp"
#include "tests/support/target_square.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

using bdisp::test::expect_sample_matches_expectation;
using bdisp::test::expected_with_exact_gas_mass;
using bdisp::test::GasMassExpectation;
using bdisp::test::run_bdisp;
using bdisp::test::slurp;
using bdisp::test::temp_dir;
using bdisp::test::write_target_square;
namespace fs = std::filesystem;

namespace {

// The default IFS-like statistics of bdisp synth at lead 18 h (docs/synth.md):
// wind RMS 1.3 + 0.085 L split over u and v, T 0.5 + 0.012 L K, p 8 + 0.25 L Pa.
fs::path write_models(const fs::path& dir) {
    const double l = 18, w = 1.3 + 0.085 * l, t = 0.5 + 0.012 * l, p = 8 + 0.25 * l;
    const fs::path f = dir / "models.json";
    std::ofstream(f) << "{\"models\": [{\"lead_h\": 18, \"variable\": \"u\", \"r0\": " << w * w / 2
                     << ", \"z_m\": " << 1500 + 10 * l
                     << "}, {\"lead_h\": 18, \"variable\": \"v\", \"r0\": " << w * w / 2
                     << ", \"z_m\": " << 1500 + 10 * l << "}, {\"lead_h\": 18, \"variable\": \"t\", \"r0\": " << t * t
                     << ", \"z_m\": " << 1200 + 8 * l << "}, {\"lead_h\": 18, \"variable\": \"p\", \"r0\": " << p * p
                     << ", \"z_m\": " << 3000 + 20 * l << "}]}";
    return f;
}

}  // namespace

TEST(CliMonteCarlo, AnalyticEllipseHoldsTheDispersedAscents) {
    const auto dir = temp_dir("cli-mc");
    const std::string src = BDISP_SOURCE_DIR;
    const auto r =
        run_bdisp("montecarlo --models '" + write_models(dir).string() + "' --lead-h 18 --balloon '" + src +
                  "/samples/balloon-dtft1.json' --launch 2007-02-24T10:00Z --wind-profile '" + src +
                  "/samples/wind-profile-arbatax.csv' --runs 1000 --seed 7 --method eq10 --sensitivity numeric "
                  "--altitudes-m 20000,30000 --out '" +
                  (dir / "out").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(slurp(dir / "out" / "coverage.json"));
    EXPECT_EQ(j["runs"], 1000);
    EXPECT_EQ(j["seed"], 7);
    EXPECT_NEAR(j["probability"].get<double>(), 0.997, 1e-12);
    const auto& top = j["rows"][1];
    EXPECT_EQ(top["altitude_m"], 30000.0);
    EXPECT_EQ(top["n_runs"], 1000);
    EXPECT_GE(top["inside_frac"].get<double>(), 0.99);
    EXPECT_NEAR(top["sigma_ratio_east"].get<double>(), 1.0, 0.10);
    EXPECT_NEAR(top["sigma_ratio_north"].get<double>(), 1.0, 0.10);
    EXPECT_NEAR(top["sample_correlation"].get<double>(), top["analytic_correlation"].get<double>(), 0.1);
    EXPECT_LT(top["inside_frac_wind_only"].get<double>(), top["inside_frac"].get<double>());
    EXPECT_TRUE(fs::exists(dir / "out" / "montecarlo.png"));
    // points.csv: a header and one row per run and altitude.
    const std::string points = slurp(dir / "out" / "points.csv");
    EXPECT_EQ(std::count(points.begin(), points.end(), '\n'), 1 + 2 * 1000);
}

TEST(CliMonteCarlo, BadUsageIsExitTwo) {
    const auto dir = temp_dir("cli-mc-bad");
    const std::string src = BDISP_SOURCE_DIR;
    const std::string base = "montecarlo --models '" + write_models(dir).string() + "' --lead-h 18 --balloon '" + src +
                             "/samples/balloon-dtft1.json' --out '" + (dir / "o").string() + "'";
    EXPECT_EQ(run_bdisp(base + " --launch 2007-02-24T25:00").exit_code, 2);
    EXPECT_EQ(run_bdisp(base + " --launch 2007-02-24T10:00 --altitudes-m 30000,20000").exit_code, 2);
    EXPECT_EQ(run_bdisp(base + " --launch 2007-02-24T10:00 --probability 0").exit_code, 2);
    EXPECT_EQ(run_bdisp("montecarlo --help").exit_code, 0);
}

// --float-hours: every run flies on through float; coverage.json's float_rows (float+1h, float+2h) count every
// run, points.csv has a row per run and float hour beside the altitudes' (event column), the same bytes on one
// thread and two, and the float flags' misuse is exit 2 naming the flag.
TEST(CliMonteCarlo, FloatHoursFlyEveryRunOnThroughFloat) {
    const auto dir = temp_dir("cli-mc-float");
    const std::string src = BDISP_SOURCE_DIR;
    const std::string base = "montecarlo --models '" + write_models(dir).string() + "' --lead-h 18 --balloon '" + src +
                             "/samples/balloon-dtft1.json' --launch 2007-02-24T10:00Z --wind-profile '" + src +
                             "/samples/wind-profile-arbatax.csv' --runs 12 --seed 3 --altitudes-m 20000 --no-plots";
    std::string points[2];
    for (const int threads : {1, 2}) {
        const fs::path out = dir / ("t" + std::to_string(threads));
        const auto r = run_bdisp(base + " --float-hours 2 --float-tau-h 12 --threads " + std::to_string(threads) +
                                 " --out '" + out.string() + "'");
        ASSERT_EQ(r.exit_code, 0) << r.err;
        EXPECT_NE(r.out.find("float+2h: 12 at float"), std::string::npos) << r.out;
        const auto j = nlohmann::json::parse(slurp(out / "coverage.json"));
        EXPECT_EQ(j["float_hours"], 2);
        EXPECT_EQ(j["float_tau_u_h"], 12.0);
        ASSERT_EQ(j["float_rows"].size(), 2u);
        for (int h = 0; h < 2; ++h) {
            const auto& row = j["float_rows"][h];
            EXPECT_EQ(row["event"], "float+" + std::to_string(h + 1) + "h");
            EXPECT_NEAR(row["time_since_launch_s"].get<double>() - j["nominal_float_start_time_s"].get<double>(),
                        3600.0 * (h + 1), 1e-6);
            EXPECT_EQ(row["n_runs"], 12);
            EXPECT_EQ(row["n_floating"].get<int>() + row["n_ascending"].get<int>() + row["n_failed"].get<int>(), 12);
            EXPECT_GT(row["sample_sigma_east_m"].get<double>(), 0.0);
        }
        // The spread grows through the float.
        EXPECT_GT(j["float_rows"][1]["sample_std_east_m"].get<double>(), j["float_rows"][0]["sample_std_east_m"]);
        points[threads - 1] = slurp(out / "points.csv");
        EXPECT_EQ(std::count(points[threads - 1].begin(), points[threads - 1].end(), '\n'), 1 + 12 * 3);
        EXPECT_NE(points[threads - 1].find(",float+2h\n"), std::string::npos);
    }
    EXPECT_EQ(points[0], points[1]);
    const auto no_hours = run_bdisp(base + " --float-tau-h 12 --out '" + (dir / "x").string() + "'");
    EXPECT_EQ(no_hours.exit_code, 2);
    EXPECT_NE(no_hours.err.find("--float-tau-h needs --float-hours"), std::string::npos) << no_hours.err;
    const auto no_tau = run_bdisp(base + " --float-hours 2 --out '" + (dir / "y").string() + "'");
    EXPECT_EQ(no_tau.exit_code, 2);
    EXPECT_NE(no_tau.err.find("--float-tau-h"), std::string::npos) << no_tau.err;
}

TEST(CliPlotSensitivity, DrawsAnalyticAndNumericAlongTheSampleAscent) {
    const auto dir = temp_dir("cli-plot-sens");
    const std::string src = BDISP_SOURCE_DIR;
    const auto r = run_bdisp("plot sensitivity --balloon '" + src +
                             "/samples/balloon-dtft1.json' --launch 2007-02-24T10:00Z "
                             "--wind-profile '" +
                             src + "/samples/wind-profile-arbatax.csv' --out '" + (dir / "s.svg").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string svg = slurp(dir / "s.svg");
    EXPECT_NE(svg.find("<svg"), std::string::npos);
    EXPECT_NE(svg.find("analytic (Eqs. 11-18)"), std::string::npos);
    EXPECT_NE(svg.find("numeric (simulator"), std::string::npos);
    EXPECT_EQ(
        run_bdisp("plot sensitivity --launch 2007-02-24T10:00Z --out '" + (dir / "x.png").string() + "'").exit_code, 2);
}

namespace {

// Acceptance (docs/dispersion.md): Monte Carlo, 1000 runs, default flags (LinCov), sample balloon on the
// standard atmosphere with the Arbatax wind profile: sample/LinCov sigma within 0.95-1.05 from
// 5 km to the top, E-N correlation within 0.05, coverage of the P = 0.997 ellipse within 3
// binomial standard errors, every run counted. Beside it, Eq. (10) with the paper's analytic
// sensitivities against the same sample (the gap, printed for docs/dispersion.md).
void check_lincov_against_monte_carlo(const std::string& launch, const std::string& label) {
    const auto dir = temp_dir("cli-mc-accept-" + label);
    const std::string src = BDISP_SOURCE_DIR;
    const std::string alts = "5000,10000,15000,20000,25000,30000";
    const std::string common = " --lead-h 18 --balloon '" + src + "/samples/balloon-dtft1.json' --launch " + launch +
                               " --wind-profile '" + src + "/samples/wind-profile-arbatax.csv'";
    const auto models = write_models(dir).string();
    const auto r = run_bdisp("montecarlo --models '" + models + "'" + common + " --runs 1000 --seed 7 --altitudes-m " +
                             alts + " --no-plots --out '" + (dir / "mc").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(slurp(dir / "mc" / "coverage.json"));
    EXPECT_EQ(j["method"], "lincov");
    // Eq. (10) with the analytic sensitivities on the same nominal ascent.
    const auto traj = (dir / "traj.csv").string();
    const auto p = run_bdisp("predict --balloon '" + src + "/samples/balloon-dtft1.json' --launch " + launch +
                             " --wind-profile '" + src +
                             "/samples/wind-profile-arbatax.csv' --sensitivity analytic --out '" + traj + "'");
    ASSERT_EQ(p.exit_code, 0) << p.err;
    const auto d = run_bdisp("disperse --method eq10 --models '" + models + "' --lead-h 18 --trajectory '" + traj +
                             "' --altitudes-m " + alts + " --no-plots --out '" + (dir / "eq10").string() + "'");
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const auto eq10 = nlohmann::json::parse(slurp(dir / "eq10" / "summary.json"));
    ASSERT_EQ(j["rows"].size(), 6u);
    for (std::size_t k = 0; k < 6; ++k) {
        const auto& row = j["rows"][k];
        const double h = row["altitude_m"].get<double>();
        EXPECT_EQ(row["n_runs"], 1000) << h;  // every run counts
        EXPECT_NEAR(row["sigma_ratio_east"].get<double>(), 1.0, 0.05) << label << " " << h << " m";
        EXPECT_NEAR(row["sigma_ratio_north"].get<double>(), 1.0, 0.05) << label << " " << h << " m";
        EXPECT_NEAR(row["sample_correlation"].get<double>(), row["analytic_correlation"].get<double>(), 0.05)
            << label << " " << h << " m";
        const double se = std::sqrt(0.997 * 0.003 / 1000.0);
        EXPECT_NEAR(row["inside_frac"].get<double>(), 0.997, 3.0 * se) << label << " " << h << " m";
        // The gas-mass mixture's ellipse (the default beside LinCov's) holds P too.
        ASSERT_TRUE(row["gas_mass_mixture"].is_object()) << label << " " << h << " m";
        EXPECT_NEAR(row["gas_mass_mixture"]["inside_frac"].get<double>(), 0.997, 3.0 * se) << label << " " << h << " m";
        const auto& e = eq10["rows"][k];
        std::printf(
            "%s %5.0f m: sample/LinCov E %.3f N %.3f corr %+.3f/%+.3f inside %.3f (3 sigma %.3f); "
            "sample/Eq10-analytic E %.3f N %.3f; n_short %d\n",
            label.c_str(), h, row["sigma_ratio_east"].get<double>(), row["sigma_ratio_north"].get<double>(),
            row["sample_correlation"].get<double>(), row["analytic_correlation"].get<double>(),
            row["inside_frac"].get<double>(), row["inside_frac_3sigma"].get<double>(),
            row["sample_sigma_east_m"].get<double>() / e["sigma_east_m"].get<double>(),
            row["sample_sigma_north_m"].get<double>() / e["sigma_north_m"].get<double>(), row["n_short"].get<int>());
    }
}

}  // namespace

TEST(CliMonteCarloAcceptance, LinCovHoldsTheDispersedAscentsOfADaytimeLaunch) {
    check_lincov_against_monte_carlo("2007-02-24T10:00Z", "day");
}

// The night launch (docs/dispersion.md, "The night launch" and "The gas-mass mixture"). LinCov's
// Jacobians are right at night (LinCovJacobian.* on a night ascent), but the sample is not Gaussian: the
// gas-mass error is 71% of the sigma_E variance at 20 km at night and the drift is convex in it (less gas:
// a slower ascent, longer in the wind), so LinCov's single-Gaussian ellipse holds 99.3-99.4%, not 99.7%.
// The library's gas-mass mixture (the default: the gas-mass error over re-flown ascents with LinCov of
// the atmospheric errors, interpolated between them in the gas mass) gives the ellipse that holds P of the mixture;
// the Monte Carlo is checked against it: coverage within 3 binomial SE of P, sigma about the mean within
// 5%, correlation within 0.05. The test-side expectation (tests/support/gas_mass_expectation.hpp: bdisp
// disperse re-flown on a xi grid, the trapezoid over xi, a polar quadrature of each Gaussian's
// probability) is an independent check of what the mixture says of LinCov's ellipse and of its RMS.
TEST(CliMonteCarloAcceptance, NightLaunchIsHeldByTheGasMassMixtureEllipse) {
    const auto dir = temp_dir("cli-mc-accept-night");
    const std::string src = BDISP_SOURCE_DIR;
    const std::string alts = "5000,10000,15000,20000,25000,30000";
    const std::string atm = " --launch 2007-02-24T22:00Z --wind-profile '" + src + "/samples/wind-profile-arbatax.csv'";
    const auto models = write_models(dir).string();
    const auto r = run_bdisp("montecarlo --models '" + models + "' --lead-h 18 --balloon '" + src +
                             "/samples/balloon-dtft1.json'" + atm + " --runs 1000 --seed 7 --altitudes-m " + alts +
                             " --no-plots --out '" + (dir / "mc").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("gas-mass mixture: 9 re-flown ascents"), std::string::npos) << r.err;
    const auto j = nlohmann::json::parse(slurp(dir / "mc" / "coverage.json"));
    ASSERT_EQ(j["rows"].size(), 6u);
    const double p = j["probability"].get<double>();
    const GasMassExpectation e = expected_with_exact_gas_mass(dir, "--models '" + models + "' --lead-h 18" + atm,
                                                              src + "/samples/balloon-dtft1.json", alts, j);
    ASSERT_EQ(e.inside_frac.size(), 6u);
    for (std::size_t k = 0; k < 6; ++k) {
        const auto& row = j["rows"][k];
        const double h = row["altitude_m"].get<double>();
        EXPECT_EQ(row["n_runs"], 1000) << h;
        // The Monte Carlo against the library's mixture, and the mixture against the test-side expectation.
        const bdisp::test::MixtureCheck c = bdisp::test::expect_sample_held_by_mixture(row, p, e, k, 1000);
        // The mixture is measurably off the linear theory: LinCov's ellipse holds less than P, and the
        // Monte Carlo's count in it agrees within 3 binomial SE.
        const double lin = c.lincov_probability;
        EXPECT_LT(lin, 0.9955) << h << " m: the convex gas-mass response puts runs outside LinCov's ellipse";
        EXPECT_NEAR(row["inside_frac"].get<double>(), lin, 3.0 * std::sqrt(lin * (1.0 - lin) / 1000.0)) << h << " m";
        expect_sample_matches_expectation(row, e, k, 1000);
        std::printf(
            "night %5.0f m: inside the mixture's ellipse %.3f (P %.3f), LinCov's %.3f (mixture %.4f, test-side %.4f); "
            "k %.3f (LinCov %.3f); sample/mixture sigma E %.3f N %.3f\n",
            h, c.inside_frac, p, row["inside_frac"].get<double>(), lin, e.inside_frac[k], c.k, j["k"].get<double>(),
            c.sd_ratio_east, c.sd_ratio_north);
    }
}

// montecarlo --target: the fraction of all runs inside a target area beside the analytic probability of
// LinCov's Gaussian (docs/dispersion.md, "Target area"). A square around the nominal point whose half-side
// is twice the larger 1-sigma semi-axis (it holds the 2-sigma ellipse; P about 0.9-0.98): the Monte Carlo
// fraction within 3 binomial SE of P, and P inside the exact 95% interval's neighbourhood. A square 3
// degrees away: no run inside and P < 1e-3.
TEST(CliMonteCarlo, TargetFractionAgreesWithTheAnalyticProbability) {
    const auto dir = temp_dir("cli-mc-target");
    const std::string src = BDISP_SOURCE_DIR;
    const std::string common = "montecarlo --models '" + write_models(dir).string() + "' --lead-h 18 --balloon '" +
                               src + "/samples/balloon-dtft1.json' --launch 2007-02-24T10:00Z --wind-profile '" + src +
                               "/samples/wind-profile-arbatax.csv' --seed 3 --threads 2 --altitudes-m 25000 --no-plots";
    // The nominal point and the LinCov covariance at 25 km, from one run.
    const auto first = run_bdisp(common + " --runs 1 --out '" + (dir / "one").string() + "'");
    ASSERT_EQ(first.exit_code, 0) << first.err;
    const auto row0 = nlohmann::json::parse(slurp(dir / "one" / "coverage.json"))["rows"][0];
    const double lat = row0["nominal_lat_deg"], lon = row0["nominal_lon_deg"];
    const double se = row0["analytic_sigma_east_m"], sn = row0["analytic_sigma_north_m"];
    const double half_m = 2.0 * bdisp::test::larger_semi_axis_m(se, sn, row0["analytic_correlation"]);
    const double half_lat = half_m / 111132.0, half_lon = half_m / (111320.0 * std::cos(lat * std::numbers::pi / 180));
    const fs::path near = write_target_square(dir, "near.geojson", lat, lon, half_lat, half_lon);
    const fs::path far = write_target_square(dir, "far.geojson", lat + 3.0, lon + 3.0, 0.2, 0.2);

    const int runs = 300;
    const auto r = run_bdisp(common + " --runs " + std::to_string(runs) + " --target '" + near.string() + "' --out '" +
                             (dir / "near").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(slurp(dir / "near" / "coverage.json"));
    const auto& row = j["rows"][0];
    const double p = row["target_probability"], frac = row["target_inside_frac"];
    EXPECT_GT(p, 0.85);
    EXPECT_LT(p, 0.995);
    EXPECT_LT(row["target_probability_error"].get<double>(), 1e-6);
    EXPECT_NEAR(frac, p, 3.0 * std::sqrt(p * (1.0 - p) / runs));
    EXPECT_DOUBLE_EQ(frac, row["target_n_inside"].get<double>() / runs);
    const auto ci = row["target_inside_interval_95"];
    EXPECT_LE(ci[0].get<double>(), frac);
    EXPECT_GE(ci[1].get<double>(), frac);
    EXPECT_NE(r.out.find("inside the target"), std::string::npos) << r.out;
    // The default P is the gas-mass mixture's; the single Gaussian's beside it.
    EXPECT_EQ(row["target_probability_method"], "mixture");
    const double pg = row["target_probability_gaussian"];
    EXPECT_NEAR(frac, pg, 3.0 * std::sqrt(pg * (1.0 - pg) / runs));
    std::printf(
        "near target at 25 km: %d/%d runs inside (%.4f, 95%% %.4f-%.4f), P of the mixture %.4f, of LinCov's "
        "single Gaussian %.4f\n",
        row["target_n_inside"].get<int>(), runs, frac, ci[0].get<double>(), ci[1].get<double>(), p, pg);

    const auto f =
        run_bdisp(common + " --runs 50 --target '" + far.string() + "' --out '" + (dir / "far").string() + "'");
    ASSERT_EQ(f.exit_code, 0) << f.err;
    const auto fr = nlohmann::json::parse(slurp(dir / "far" / "coverage.json"))["rows"][0];
    EXPECT_EQ(fr["target_inside_frac"].get<double>(), 0.0);
    EXPECT_LT(fr["target_probability"].get<double>(), 1e-3);

    // A target that cannot be read: one sentence naming --target, exit 1.
    const auto bad = run_bdisp(common + " --runs 1 --target '" + (dir / "missing.geojson").string() + "' --out '" +
                               (dir / "bad").string() + "'");
    EXPECT_EQ(bad.exit_code, 1);
    EXPECT_NE(bad.err.find("--target"), std::string::npos) << bad.err;
}
