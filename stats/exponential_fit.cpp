#include "stats/exponential_fit.hpp"

#include <fmt/core.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace bdisp::stats {

double exponential_acf(double lag_m, double r0, double z_m) noexcept { return r0 * std::exp(-std::abs(lag_m) / z_m); }

std::array<double, 2> exponential_acf_jacobian(double lag_m, double r0, double z_m) noexcept {
    const double d = std::abs(lag_m), e = std::exp(-d / z_m);
    return {e, r0 * d * e / (z_m * z_m)};
}

ExponentialFit fit_exponential(const AcfCurve& curve, double max_lag_m, std::optional<std::array<double, 2>> start) {
    std::vector<double> x, y, w;
    for (std::size_t l = 0; l < curve.r.size(); ++l)
        if (curve.n_products[l] > 0.0 && std::isfinite(curve.r[l]) && std::isfinite(curve.lag_m[l]) &&
            curve.lag_m[l] <= max_lag_m) {
            x.push_back(curve.lag_m[l]);
            y.push_back(curve.r[l]);
            w.push_back(curve.n_products[l]);
        }
    const auto n = x.size();
    if (n < 3)
        throw FitError(
            FitError::Reason::too_few_lags,
            fmt::format("the autocorrelation has {} lag bin(s) with products up to {} m, a fit needs at least 3", n,
                        max_lag_m));
    double wsum = 0.0;
    for (double wi : w) wsum += wi;
    for (double& wi : w) wi /= wsum;
    double min_pos_lag = max_lag_m;
    for (double xi : x)
        if (xi > 0.0) min_pos_lag = std::min(min_pos_lag, xi);

    double r0 = y[0], z = 0.0;
    if (start) {
        r0 = (*start)[0];
        z = (*start)[1];
    } else {
        if (!(r0 > 0.0))
            throw FitError(FitError::Reason::nonpositive_variance,
                           fmt::format("the autocorrelation at the smallest lag ({} m) is {}, not positive", x[0], r0));
        z = x.back();
        for (std::size_t i = 1; i < n; ++i)
            if (y[i] < r0 / std::exp(1.0)) {
                const double f = (y[i - 1] - r0 / std::exp(1.0)) / (y[i - 1] - y[i]);
                z = std::max(x[i - 1] + f * (x[i] - x[i - 1]), min_pos_lag);
                break;
            }
    }
    if (!(r0 > 0.0) || !(z > 0.0))
        throw FitError(FitError::Reason::nonpositive_variance,
                       fmt::format("the fit cannot start from R0 = {}, Z = {} m", r0, z));

    auto cost_of = [&](double a, double b) {
        double c = 0.0;
        for (std::size_t i = 0; i < n; ++i) {
            const double r = y[i] - exponential_acf(x[i], a, b);
            c += w[i] * r * r;
        }
        return c;
    };
    // Levenberg-Marquardt with Marquardt's scaling: (J'WJ + lambda diag(J'WJ)) delta = J'W r.
    double cost = cost_of(r0, z), lambda = 1e-3;
    bool converged = false;
    int it = 0;
    for (; it < 200 && !converged; ++it) {
        Eigen::Matrix2d a = Eigen::Matrix2d::Zero();
        Eigen::Vector2d g = Eigen::Vector2d::Zero();
        for (std::size_t i = 0; i < n; ++i) {
            const auto j = exponential_acf_jacobian(x[i], r0, z);
            const Eigen::Vector2d jv(j[0], j[1]);
            const double r = y[i] - exponential_acf(x[i], r0, z);
            a += w[i] * jv * jv.transpose();
            g += w[i] * r * jv;
        }
        for (;;) {
            Eigen::Matrix2d m = a;
            m.diagonal() *= 1.0 + lambda;
            const Eigen::Vector2d delta = m.ldlt().solve(g);
            const double r0n = r0 + delta[0], zn = z + delta[1];
            const double cn = (r0n > 0.0 && zn > 0.0) ? cost_of(r0n, zn) : std::numeric_limits<double>::infinity();
            if (cn <= cost) {
                const bool small = std::abs(delta[0]) <= 1e-10 * std::abs(r0) && std::abs(delta[1]) <= 1e-10 * z;
                const bool flat = cost - cn <= 1e-15 * cost;
                r0 = r0n;
                z = zn;
                cost = cn;
                lambda = std::max(lambda / 10.0, 1e-12);
                converged = small || flat;
                break;
            }
            lambda *= 10.0;
            if (lambda > 1e16) {  // no descent along any damped step: a stationary point
                converged = true;
                break;
            }
        }
        if (z > 1e3 * max_lag_m) break;
    }
    if (!converged)
        throw FitError(
            FitError::Reason::no_convergence,
            fmt::format("the exponential fit did not converge in {} iterations (last R0 = {}, Z = {} m)", it, r0, z));
    // Polish: Gauss-Newton steps to the zero of the gradient J'W r. LM stops when the cost is flat
    // to 1e-15, which leaves the parameters only to about sqrt(1e-15) ~ 3e-8 (the cost is quadratic
    // about its minimum), so two curves equal to rounding (the same sums added in another order: the
    // ranks of `mpirun bdisp stats`) would give fits apart by 1e-8. The gradient is exact to
    // rounding: these steps take the fit to the minimum to within its conditioning times 1e-16.
    for (int polish = 0; polish < 20 && z <= 1e3 * max_lag_m; ++polish) {
        Eigen::Matrix2d a = Eigen::Matrix2d::Zero();
        Eigen::Vector2d g = Eigen::Vector2d::Zero();
        for (std::size_t i = 0; i < n; ++i) {
            const auto j = exponential_acf_jacobian(x[i], r0, z);
            const Eigen::Vector2d jv(j[0], j[1]);
            a += w[i] * jv * jv.transpose();
            g += w[i] * (y[i] - exponential_acf(x[i], r0, z)) * jv;
        }
        const Eigen::Vector2d delta = a.ldlt().solve(g);
        const double r0n = r0 + delta[0], zn = z + delta[1];
        if (!(r0n > 0.0) || !(zn > 0.0) || !std::isfinite(r0n) || !std::isfinite(zn)) break;
        const double cn = cost_of(r0n, zn);
        if (!(cn <= cost * (1.0 + 1e-12))) break;  // not near the minimum after all: keep LM's answer
        r0 = r0n;
        z = zn;
        cost = cn;
        if (std::abs(delta[0]) <= 1e-15 * std::abs(r0) && std::abs(delta[1]) <= 1e-15 * z) break;
    }
    if (z < min_pos_lag || z > max_lag_m)
        throw FitError(FitError::Reason::length_out_of_range,
                       fmt::format("the fitted correlation length Z = {:.1f} m is outside the lag range {} to {} m", z,
                                   min_pos_lag, max_lag_m));
    return {r0, z, std::sqrt(cost), it, static_cast<int>(n)};
}

double quantile(std::vector<double> values, double q) {
    if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
    std::sort(values.begin(), values.end());
    const double h = q * static_cast<double>(values.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(h));
    const auto hi = std::min(lo + 1, values.size() - 1);
    return values[lo] + (h - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

ErrorModel fit_error_model(const ErrorAccumulator& acc, Variable variable, Estimator estimator) {
    const auto& opt = acc.options();
    if (acc.n_used() < opt.min_pairs)
        throw FitError(
            FitError::Reason::too_few_pairs,
            fmt::format("{} forecast-analysis pair(s), a fit needs at least {}", acc.n_used(), opt.min_pairs));
    ErrorModel out;
    out.variable = variable;
    out.estimator = estimator;
    out.n_pairs = acc.n_used();
    out.from = acc.first_base_time();
    out.to = acc.last_base_time();
    out.empirical = acc.summary(estimator).acf[index_of(variable)];
    const auto fit = fit_exponential(out.empirical, opt.max_lag_m);
    out.r0 = fit.r0;
    out.z_m = fit.z_m;
    out.fit_rmse = fit.rmse;
    out.n_bootstrap = opt.n_bootstrap;
    if (opt.n_bootstrap == 0) return out;
    std::vector<double> r0s, zs;
    AcfCurve rep = out.empirical;
    for (const auto& r : acc.bootstrap_acf(estimator, variable)) {
        rep.r = r;
        try {
            const auto f = fit_exponential(rep, opt.max_lag_m, std::array<double, 2>{fit.r0, fit.z_m});
            r0s.push_back(f.r0);
            zs.push_back(f.z_m);
            out.z_replicates_m.push_back(f.z_m);
        } catch (const FitError&) {
            ++out.n_bootstrap_failed;
            out.z_replicates_m.push_back(std::numeric_limits<double>::quiet_NaN());
        }
    }
    if (r0s.size() >= 20) {
        out.r0_ci = {quantile(r0s, 0.025), quantile(r0s, 0.975)};
        out.z_ci_m = {quantile(zs, 0.025), quantile(zs, 0.975)};
    }
    return out;
}

}  // namespace bdisp::stats
