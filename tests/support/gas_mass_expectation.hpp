#pragma once
// The Monte Carlo's expectation with the gas-mass error taken exactly and the atmospheric errors
// linearly (LinCov given the gas mass), through the bdisp binary: what the LinCov acceptance tests
// compare a 1000-run sample with where the gas-mass response is not linear (docs/dispersion.md,
// "The night launch: the gas-mass error is not linear").

#include "core/geodesy.hpp"
#include "tests/support/cli.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

namespace bdisp::test {

// The Monte Carlo's expectation with the gas-mass error taken exactly (docs/dispersion.md, "The
// night launch: the gas-mass error is not linear"): conditionally on the gas-mass error
// dM = xi sigma_M the ascent is re-flown (its offset g(xi) from the nominal at each altitude) and
// LinCov on that ascent gives the covariance C(xi) of the atmospheric errors alone; the sample is
// then the mixture over xi ~ N(0, 1) of N(g(xi), C(xi)). Its coverage of the nominal LinCov ellipse
// is the integral over xi of the Gaussian probability of the ellipse's disc, and its second moments
// are the mean of C(xi) + g g^T. What is left out: the nonlinearity in the atmospheric errors given
// the gas mass (the Monte Carlo then shows it). Trapezoid over xi in [-5, 5] (spectrally accurate
// for a Gaussian weight: step 0.5 on [-5, 5] and 0.25 on [-6, 6] give the same night coverage to
// the fourth decimal). `source`: the disperse
// flags of the scenario but the balloon (models, lead, launch, atmosphere), `coverage` the Monte
// Carlo's coverage.json (the ellipse, sigma_M, the altitudes).
struct GasMassExpectation {
    std::vector<double> inside_frac, rms_east_m, rms_north_m, correlation;
};

// P(|w| <= k) for w ~ N(m, c) in the plane: Simpson's rule in r on [0, k], the trapezoid (exact for
// the periodic integrand) in the angle.
inline double gaussian_disc_probability(double m0, double m1, double c00, double c01, double c11, double k) {
    const double det = c00 * c11 - c01 * c01, i00 = c11 / det, i01 = -c01 / det, i11 = c00 / det;
    const int nr = 256, nt = 256;
    double total = 0.0;
    for (int ir = 0; ir <= nr; ++ir) {
        const double r = k * ir / nr, wr = (ir == 0 || ir == nr) ? 1.0 : (ir % 2 ? 4.0 : 2.0);
        double ring = 0.0;
        for (int it = 0; it < nt; ++it) {
            const double t = 2.0 * std::numbers::pi * it / nt, x = r * std::cos(t) - m0, y = r * std::sin(t) - m1;
            ring += std::exp(-0.5 * (i00 * x * x + 2.0 * i01 * x * y + i11 * y * y));
        }
        total += wr * r * ring * (2.0 * std::numbers::pi / nt);
    }
    return total * (k / nr / 3.0) / (2.0 * std::numbers::pi * std::sqrt(det));
}

inline GasMassExpectation expected_with_exact_gas_mass(const std::filesystem::path& dir, const std::string& source,
                                                       const std::string& balloon_path, const std::string& alts,
                                                       const nlohmann::json& coverage) {
    namespace fs = std::filesystem;
    fs::create_directories(dir);
    nlohmann::json balloon = nlohmann::json::parse(slurp(balloon_path));
    const double m0 = balloon["gas_mass_kg"].get<double>(), sigma_m = coverage["sigma_gas_mass_kg"].get<double>();
    const std::size_t n_alt = coverage["rows"].size();
    const double k = coverage["k"].get<double>(), step = 0.5;
    std::vector<nlohmann::json> nodes;  // summary.json rows per xi
    std::vector<double> xis;
    for (int i = -10; i <= 10; ++i) {
        const double xi = step * i;
        balloon["gas_mass_kg"] = m0 + xi * sigma_m;
        const fs::path bf = dir / ("balloon-" + std::to_string(i + 10) + ".json");
        std::ofstream(bf) << balloon.dump();
        const fs::path out = dir / ("xi-" + std::to_string(i + 10));
        const auto d = run_bdisp("disperse " + source + " --balloon '" + bf.string() + "'" +
                                 " --gas-mass-error 0 --band-draws 0 --altitudes " + alts + " --no-plots --out '" +
                                 out.string() + "'");
        EXPECT_EQ(d.exit_code, 0) << "xi " << xi << ": " << d.err;
        if (d.exit_code != 0) return {};
        nodes.push_back(nlohmann::json::parse(slurp(out / "summary.json"))["rows"]);
        xis.push_back(xi);
    }
    const auto& nominal = nodes[10];
    GasMassExpectation e;
    for (std::size_t a = 0; a < n_alt; ++a) {
        const auto& row = coverage["rows"][a];
        const double se = row["analytic_sigma_east_m"].get<double>(), sn = row["analytic_sigma_north_m"].get<double>(),
                     rho = row["analytic_correlation"].get<double>(), h = row["altitude_m"].get<double>();
        const double lat0 = nominal[a]["lat_deg"].get<double>(), lon0 = nominal[a]["lon_deg"].get<double>();
        // In units of the nominal ellipse: w = L^-1 x with L L^T = Sigma (Cholesky).
        const double l00 = se, l10 = rho * sn, l11 = sn * std::sqrt(1.0 - rho * rho);
        auto whiten = [&](double x, double y) { return std::pair<double, double>{x / l00, (y - l10 * x / l00) / l11}; };
        double w_sum = 0, inside = 0, mee = 0, mnn = 0, men = 0;
        for (std::size_t i = 0; i < xis.size(); ++i) {
            const auto& r = nodes[i][a];
            const double w = std::exp(-0.5 * xis[i] * xis[i]);
            const double ge =
                std::remainder(r["lon_deg"].get<double>() - lon0, 360.0) * bdisp::metres_per_degree_lon(lat0, h);
            const double gn = (r["lat_deg"].get<double>() - lat0) * bdisp::metres_per_degree_lat(lat0, h);
            const double cee = std::pow(r["sigma_east_m"].get<double>(), 2),
                         cnn = std::pow(r["sigma_north_m"].get<double>(), 2),
                         cen = r["cov_east_north_m2"].get<double>();
            // C in whitened units: W C W^T with W = L^-1 (columns of C whitened, then rows).
            const auto [a0, a1] = whiten(cee, cen);
            const auto [b0, b1] = whiten(cen, cnn);
            const auto [w00, w01] = whiten(a0, b0);
            const auto [w10, w11] = whiten(a1, b1);
            const auto [m0w, m1w] = whiten(ge, gn);
            inside += w * gaussian_disc_probability(m0w, m1w, w00, 0.5 * (w01 + w10), w11, k);
            mee += w * (cee + ge * ge);
            mnn += w * (cnn + gn * gn);
            men += w * (cen + ge * gn);
            w_sum += w;
        }
        e.inside_frac.push_back(inside / w_sum);
        e.rms_east_m.push_back(std::sqrt(mee / w_sum));
        e.rms_north_m.push_back(std::sqrt(mnn / w_sum));
        e.correlation.push_back(men / std::sqrt(mee * mnn));
    }
    return e;
}

// The Monte Carlo's row of coverage.json at altitude index k against the expectation: coverage within
// 3 binomial standard errors of the expected one (n_runs draws), sigma east and north within 5%.
inline void expect_sample_matches_expectation(const nlohmann::json& row, const GasMassExpectation& e, std::size_t k,
                                              int n_runs) {
    const double h = row["altitude_m"].get<double>();
    const double p = e.inside_frac[k], se = std::sqrt(p * (1.0 - p) / n_runs);
    EXPECT_NEAR(row["inside_frac"].get<double>(), p, 3.0 * se) << h << " m";
    EXPECT_NEAR(row["sample_sigma_east_m"].get<double>() / e.rms_east_m[k], 1.0, 0.05) << h << " m";
    EXPECT_NEAR(row["sample_sigma_north_m"].get<double>() / e.rms_north_m[k], 1.0, 0.05) << h << " m";
}

// The Monte Carlo's row of coverage.json at altitude index k against the library's gas-mass mixture
// (its `gas_mass_mixture`, model/gas_mass_mixture.hpp): the mixture's ellipse holds P within 3 binomial
// SE of n_runs draws, the sample's sigma about its mean within 5% of the mixture's and its correlation
// (about the nominal) within 0.05; and the independent check against the test-side expectation `e`:
// what LinCov's ellipse holds of the mixture within 3e-4, the RMS about the nominal within 0.3%.
struct MixtureCheck {
    double inside_frac = 0, sd_ratio_east = 0, sd_ratio_north = 0, lincov_probability = 0, k = 0;
};
inline MixtureCheck expect_sample_held_by_mixture(const nlohmann::json& row, double p, const GasMassExpectation& e,
                                                  std::size_t k, int n_runs) {
    const double h = row["altitude_m"].get<double>();
    const auto& m = row["gas_mass_mixture"];
    if (!m.is_object()) {
        ADD_FAILURE() << h << " m: no gas-mass mixture in coverage.json";
        return {};
    }
    // The quadrature's bound plus the normal weight beyond the flown range, 2 Phi(-5) = 5.7e-7.
    EXPECT_LT(m["probability_error"].get<double>(), 6e-7) << h << " m";
    EXPECT_NEAR(m["inside_frac"].get<double>(), p, 3.0 * std::sqrt(p * (1.0 - p) / n_runs)) << h << " m";
    const double mean_e = row["sample_mean_east_m"].get<double>(), mean_n = row["sample_mean_north_m"].get<double>();
    const double sd_e = std::sqrt(std::pow(row["sample_sigma_east_m"].get<double>(), 2) - mean_e * mean_e);
    const double sd_n = std::sqrt(std::pow(row["sample_sigma_north_m"].get<double>(), 2) - mean_n * mean_n);
    const double ms_e = m["sigma_east_m"].get<double>(), ms_n = m["sigma_north_m"].get<double>();
    EXPECT_NEAR(sd_e / ms_e, 1.0, 0.05) << h << " m";
    EXPECT_NEAR(sd_n / ms_n, 1.0, 0.05) << h << " m";
    const double me = m["mean_east_m"].get<double>(), mn = m["mean_north_m"].get<double>();
    const double rms_e = std::hypot(ms_e, me), rms_n = std::hypot(ms_n, mn);
    const double corr_nominal = (m["cov_east_north_m2"].get<double>() + me * mn) / (rms_e * rms_n);
    EXPECT_NEAR(row["sample_correlation"].get<double>(), corr_nominal, 0.05) << h << " m";
    const double lin = m["lincov_ellipse_probability"].get<double>();
    EXPECT_NEAR(lin, e.inside_frac[k], 3e-4) << h << " m";
    EXPECT_NEAR(rms_e / e.rms_east_m[k], 1.0, 0.003) << h << " m";
    EXPECT_NEAR(rms_n / e.rms_north_m[k], 1.0, 0.003) << h << " m";
    return {m["inside_frac"].get<double>(), sd_e / ms_e, sd_n / ms_n, lin, m["ellipse"]["k"].get<double>()};
}

}  // namespace bdisp::test
