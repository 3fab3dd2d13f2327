// The hindcast acceptance (docs/verification.md) on a 182-day `bdisp synth` archive with time-correlated errors (the
// defaults: tau 36 h along a run, 48 h between runs at one valid time), shared by the tests through
// the CTest fixture verify182 (the archive and catalog are built once, by VerifyArchive.Build).
// Truth: truth.json (what synth injected) and the chi^2_2 law of d^2 under a calibrated Gaussian.

#include "tests/support/cli.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <tuple>

using bdisp::test::run_bdisp;
using bdisp::test::slurp;
namespace fs = std::filesystem;

namespace {

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }
const fs::path data_dir = BDISP_VERIFY_DATA_DIR;
const fs::path catalog = data_dir / "cat.sqlite";

// The sample DTFT1 balloon floats near 30 km, so that half the ascents end just below it; with
// 1800 kg of payload instead of 3193 kg it floats about 2 km higher and every case reaches 30 km.
fs::path light_balloon() {
    auto b = nlohmann::json::parse(slurp(fs::path(BDISP_SOURCE_DIR) / "samples" / "balloon-dtft1.json"));
    b["name"] = "DTFT1 with 1800 kg of payload (floats above 30 km)";
    b["payload_mass_kg"] = 1800.0;
    const fs::path p = data_dir / "balloon-light.json";
    std::ofstream(p) << b.dump(2) << "\n";
    return p;
}

// Runs bdisp verify into a fresh folder and returns verify.json.
nlohmann::json verify(const std::string& name, const std::string& extra) {
    const fs::path out = data_dir / ("verify-" + name);
    fs::remove_all(out);
    const auto r =
        run_bdisp("verify --db " + q(catalog) + " --site arbatax --lead 12 --balloon " + q(light_balloon()) +
                  " --launch-hours 0,12 --folds 5 --altitudes 10000,20000,30000 --out " + q(out) + " " + extra);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    std::cerr << r.out;
    return nlohmann::json::parse(slurp(out / "verify.json"));
}

const nlohmann::json* coverage_at(const nlohmann::json& kind, double p) {
    for (const auto& c : kind["coverage"])
        if (std::abs(c["nominal"].get<double>() - p) < 1e-9) return &c;
    return nullptr;
}

}  // namespace

TEST(VerifyArchive, Build) {
    if (fs::exists(data_dir / "done")) GTEST_SKIP() << "the archive of " << data_dir << " is built";
    fs::remove_all(data_dir);
    fs::create_directories(data_dir);
    const auto s =
        run_bdisp("synth --out " + q(data_dir / "archive") +
                  " --days 182 --start 2007-01-01 --run-hours 0,12 --steps 6,12,18,24 --area 40.5/9.2/39.5/10.2 "
                  "--grid-step 0.5");
    ASSERT_EQ(s.exit_code, 0) << s.err;
    const auto i = run_bdisp("ingest --db " + q(catalog) + " --site arbatax --lat 39.93 --lon 9.70 --no-progress " +
                             q(data_dir / "archive"));
    ASSERT_EQ(i.exit_code, 0) << i.err;
    const auto st = run_bdisp("stats --db " + q(catalog) + " --site arbatax --leads 6,12,18,24 --estimator levels");
    ASSERT_EQ(st.exit_code, 0) << st.err;
    std::ofstream(data_dir / "done") << "ok\n";
}

// Acceptance 3: tau recovered within 20% of synth's truth, with intervals that hold it.
TEST(VerifyTemporal, TauIsRecoveredWithin20PercentWithIntervalsThatHoldIt) {
    const auto truth = nlohmann::json::parse(slurp(data_dir / "archive" / "truth.json"));
    const double tau = truth["time_correlation"]["tau_h"];
    const auto r = run_bdisp("query --db " + q(catalog) + " --temporal --format json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto rows = nlohmann::json::parse(r.out);
    ASSERT_EQ(rows.size(), 16u);  // 4 leads x 4 variables
    int held = 0;
    for (const auto& m : rows) {
        const double t = m["tau_h"];
        EXPECT_NEAR(t, tau, 0.2 * tau) << m.dump();
        ASSERT_FALSE(m["tau_ci_h"][0].is_null()) << m.dump();
        const bool holds = m["tau_ci_h"][0].get<double>() <= tau && m["tau_ci_h"][1].get<double>() >= tau;
        held += holds;
        std::cerr << "lead " << m["lead_h"] << " " << m["variable"] << ": tau " << t << " h, 95% [" << m["tau_ci_h"][0]
                  << ", " << m["tau_ci_h"][1] << "]" << (holds ? "" : "  MISSES") << "\n";
    }
    // The statistic divides out what the moving levels alone take from the correlation
    // (docs/stats.md "Correlation in time"); before that, 1 of 16 intervals held the truth (tau
    // 31-35 h). Measured after it: 13 of 16 here (T 7-9 % high, its fitted Z 12 % low on this
    // sample), 14 of 16 with synth --seed 2 (T 5-7 % low). Sixteen nominal 95 % intervals, strongly
    // correlated between leads (the runs are the same): at least 12 must hold it.
    std::cerr << held << " of " << rows.size() << " intervals hold tau = " << tau << " h\n";
    EXPECT_GE(held, 12);
}

// Acceptance 1: coverage within 3 binomial SE at 0.9 and 0.997, mean d2/2 within 10% of 1.
TEST(VerifyAcceptance, TheCovarianceEllipseHoldsItsProbabilityAt10To30Km) {
    const auto j = verify("calibrated", "");
    ASSERT_EQ(j["altitudes"].size(), 3u);
    for (const auto& a : j["altitudes"]) {
        const auto& c = a["covariance"];
        EXPECT_GE(c["cases"].get<long>(), 340) << a["altitude_m"];
        for (double p : {0.9, 0.997}) {
            const auto* cov = coverage_at(c, p);
            ASSERT_NE(cov, nullptr);
            EXPECT_LE(std::abs((*cov)["z"].get<double>()), 3.0)
                << a["altitude_m"] << " m, P " << p << ": " << cov->dump();
        }
        // Measured with LinCov (the default): 1.09 at 10 km, 1.07 at 20 and 30 km (docs/verification.md).
        EXPECT_NEAR(c["mean_half_d2"].get<double>(), 1.0, 0.1) << a["altitude_m"];
        // The PIT histogram has no trend: its chi2 test against the uniform does not reject (p >= 0.22 measured).
        EXPECT_TRUE(c["pit_chi2"].is_number());
        EXPECT_GT(c["pit_p_value"].get<double>(), 0.001) << a["altitude_m"] << ": " << c.dump();
    }
}

// Acceptance 2: the test can fail. R0 halved or Z halved shrink the ellipse (coverage below
// nominal beyond the binomial interval); Z doubled grows it (the wind variance of Eq. 10 grows
// with Z where Z is short against the ascent): coverage above nominal.
TEST(VerifyAcceptance, AWrongCatalogMissesItsNominalCoverage) {
    for (const auto& [name, flag, sign] :
         {std::tuple{"r0-half", "--r0-scale 0.5", -1}, std::tuple{"z-half", "--z-scale 0.5", -1},
          std::tuple{"z-double", "--z-scale 2", +1}}) {
        const auto j = verify(name, std::string(flag) + " --no-plots");
        for (const auto& a : j["altitudes"]) {
            const auto* cov = coverage_at(a["covariance"], 0.9);
            ASSERT_NE(cov, nullptr);
            const double z = (*cov)["z"];
            if (sign < 0)
                EXPECT_LT(z, -3.0) << name << " at " << a["altitude_m"];
            else
                EXPECT_GT(z, 3.0) << name << " at " << a["altitude_m"];
            // The interval of the observed coverage excludes the nominal.
            const double lo = (*cov)["interval_95"][0], hi = (*cov)["interval_95"][1];
            EXPECT_TRUE(0.9 < lo || 0.9 > hi) << name << " at " << a["altitude_m"];
        }
    }
}
