#include "model/float_monte_carlo.hpp"

#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "core/random.hpp"
#include "model/float_drift.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>

namespace bdisp::model {
namespace {

// The forecast wind plus a wind error given on a uniform time grid (linear between its points).
class PerturbedWind final : public AtmosphereField {
public:
    PerturbedWind(const AtmosphereField& base, double t0_s, double dt_s, const std::vector<double>& du,
                  const std::vector<double>& dv)
        : m_base(base), m_t0_s(t0_s), m_dt_s(dt_s), m_du(du), m_dv(dv) {}
    AtmosphereSample at(double lat_deg, double lon_deg, double altitude_m, double time_s) const override {
        AtmosphereSample a = m_base.at(lat_deg, lon_deg, altitude_m, time_s);
        const double x = std::clamp((time_s - m_t0_s) / m_dt_s, 0.0, static_cast<double>(m_du.size() - 1));
        const auto i = std::min(static_cast<std::size_t>(x), m_du.size() - 2);
        const double f = x - static_cast<double>(i);
        a.u_m_s += (1.0 - f) * m_du[i] + f * m_du[i + 1];
        a.v_m_s += (1.0 - f) * m_dv[i] + f * m_dv[i + 1];
        return a;
    }

private:
    const AtmosphereField& m_base;
    double m_t0_s, m_dt_s;
    const std::vector<double>& m_du;
    const std::vector<double>& m_dv;
};

}  // namespace

std::vector<FloatMonteCarloRow> float_monte_carlo(const AtmosphereField& atmosphere, double launch_time_s,
                                                  const TrajectoryPoint& start, const FloatState& p0,
                                                  const FloatErrorModel& model, double duration_s, double output_dt_s,
                                                  int runs, std::uint64_t seed, double step_s) {
    if (runs < 2) throw DataError(fmt::format("the float Monte Carlo needs at least 2 runs, not {}", runs));
    if (!(model.tau_u_s > 0.0) || !(model.tau_v_s > 0.0) || !(model.r0_u_m2_s2 >= 0.0) || !(model.r0_v_m2_s2 >= 0.0) ||
        !(std::abs(model.corr_uv) <= 1.0))
        throw DataError("the float Monte Carlo needs positive e-folding times, variances >= 0 and |rho| <= 1");
    if (!(duration_s > 0.0) || !(step_s > 0.0))
        throw DataError("the float Monte Carlo needs a positive duration and time step");
    // The start state's square root; LDLT keeps a semi-definite p0 (a zero variance) usable.
    const Eigen::LDLT<FloatState> ldlt(p0);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() >= -1e-9 * std::max(1.0, p0.norm())))
        throw DataError("the covariance at float entry is not positive semi-definite");
    const FloatState root = ldlt.transpositionsP().transpose() * FloatState(ldlt.matrixL()) *
                            ldlt.vectorD().cwiseMax(0.0).cwiseSqrt().asDiagonal();
    const double phi_u = std::exp(-step_s / model.tau_u_s), phi_v = std::exp(-step_s / model.tau_v_s);
    const double cov_uv = model.corr_uv * std::sqrt(model.r0_u_m2_s2 * model.r0_v_m2_s2);
    Eigen::Matrix2d w;
    w << model.r0_u_m2_s2 * (1.0 - phi_u * phi_u), cov_uv * (1.0 - phi_u * phi_v), cov_uv * (1.0 - phi_u * phi_v),
        model.r0_v_m2_s2 * (1.0 - phi_v * phi_v);
    const Eigen::LDLT<Eigen::Matrix2d> w_ldlt(w);
    const Eigen::Matrix2d w_root = w_ldlt.transpositionsP().transpose() * Eigen::Matrix2d(w_ldlt.matrixL()) *
                                   w_ldlt.vectorD().cwiseMax(0.0).cwiseSqrt().asDiagonal();

    const std::size_t n_grid = static_cast<std::size_t>(std::ceil(duration_s / step_s - 1e-9)) + 1;
    const std::vector<TrajectoryPoint> nominal =
        drift_at_float(atmosphere, launch_time_s, start, duration_s, output_dt_s, step_s);
    std::vector<std::vector<Eigen::Vector2d>> offsets(nominal.size());
    std::vector<double> du(n_grid), dv(n_grid);
    for (int r = 0; r < runs; ++r) {
        Rng rng(derive_seed(seed, {r}));
        Eigen::Vector4d z;
        for (int i = 0; i < 4; ++i) z(i) = rng.normal();
        const Eigen::Vector4d x0 = root * z;
        du[0] = x0(2);
        dv[0] = x0(3);
        for (std::size_t k = 1; k < n_grid; ++k) {
            const Eigen::Vector2d e = w_root * Eigen::Vector2d(rng.normal(), rng.normal());
            du[k] = phi_u * du[k - 1] + e(0);
            dv[k] = phi_v * dv[k - 1] + e(1);
        }
        TrajectoryPoint s = start;
        s.lon_deg += x0(0) / metres_per_degree_lon(start.lat_deg, start.altitude_m);
        s.lat_deg += x0(1) / metres_per_degree_lat(start.lat_deg, start.altitude_m);
        const PerturbedWind field(atmosphere, launch_time_s + start.time_s, step_s, du, dv);
        const std::vector<TrajectoryPoint> run =
            drift_at_float(field, launch_time_s, s, duration_s, output_dt_s, step_s);
        for (std::size_t i = 0; i < nominal.size() && i < run.size(); ++i) {
            const TrajectoryPoint& n = nominal[i];
            offsets[i].emplace_back(
                std::remainder(run[i].lon_deg - n.lon_deg, 360.0) * metres_per_degree_lon(n.lat_deg, n.altitude_m),
                (run[i].lat_deg - n.lat_deg) * metres_per_degree_lat(n.lat_deg, n.altitude_m));
        }
    }
    std::vector<FloatMonteCarloRow> out;
    for (std::size_t i = 0; i < nominal.size(); ++i) {
        FloatMonteCarloRow row;
        row.time_s = nominal[i].time_s;
        for (const auto& o : offsets[i]) row.mean_m += o;
        const double n = static_cast<double>(offsets[i].size());
        row.mean_m /= n;
        for (const auto& o : offsets[i]) row.cov_m2 += (o - row.mean_m) * (o - row.mean_m).transpose();
        row.cov_m2 /= n - 1.0;
        out.push_back(row);
    }
    return out;
}

}  // namespace bdisp::model
