#include "model/float_monte_carlo.hpp"

#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "core/random.hpp"
#include "model/float_drift.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>

namespace bdisp::model {

AtmosphereSample FloatWindErrorField::at(double lat_deg, double lon_deg, double altitude_m, double time_s) const {
    AtmosphereSample a = m_base.at(lat_deg, lon_deg, altitude_m, time_s);
    const std::vector<double>& du = m_error.du_m_s;
    const std::vector<double>& dv = m_error.dv_m_s;
    if (du.size() < 2) {
        a.u_m_s += du.empty() ? 0.0 : du[0];
        a.v_m_s += dv.empty() ? 0.0 : dv[0];
        return a;
    }
    const double x = std::clamp((time_s - m_t0_s) / m_error.step_s, 0.0, static_cast<double>(du.size() - 1));
    const auto i = std::min(static_cast<std::size_t>(x), du.size() - 2);
    const double f = x - static_cast<double>(i);
    a.u_m_s += (1.0 - f) * du[i] + f * du[i + 1];
    a.v_m_s += (1.0 - f) * dv[i] + f * dv[i + 1];
    return a;
}

std::vector<FloatMonteCarloRow> float_monte_carlo(const AtmosphereField& atmosphere, double launch_time_s,
                                                  const TrajectoryPoint& start, const FloatState& p0,
                                                  const FloatErrorModel& model, double duration_s, double output_dt_s,
                                                  int runs, std::uint64_t seed, double step_s) {
    if (runs < 2) throw DataError(fmt::format("the float Monte Carlo needs at least 2 runs, not {}", runs));
    if (!(duration_s > 0.0) || !(step_s > 0.0))
        throw DataError("the float Monte Carlo needs a positive duration and time step");
    // The start state's square root; LDLT keeps a semi-definite p0 (a zero variance) usable.
    const Eigen::LDLT<FloatState> ldlt(p0);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() >= -1e-9 * std::max(1.0, p0.norm())))
        throw DataError("the covariance at float entry is not positive semi-definite");
    const FloatState root = ldlt.transpositionsP().transpose() * FloatState(ldlt.matrixL()) *
                            ldlt.vectorD().cwiseMax(0.0).cwiseSqrt().asDiagonal();
    const FloatWindErrorSteps steps(model, step_s);

    const std::size_t n_grid = static_cast<std::size_t>(std::ceil(duration_s / step_s - 1e-9)) + 1;
    const std::vector<TrajectoryPoint> nominal =
        drift_at_float(atmosphere, launch_time_s, start, duration_s, output_dt_s, step_s);
    std::vector<std::vector<Eigen::Vector2d>> offsets(nominal.size());
    FloatWindErrorDraw error;
    error.step_s = step_s;
    error.du_m_s.resize(n_grid);
    error.dv_m_s.resize(n_grid);
    for (int r = 0; r < runs; ++r) {
        Rng rng(derive_seed(seed, {r}));
        Eigen::Vector4d z;
        for (int i = 0; i < 4; ++i) z(i) = rng.normal();
        const Eigen::Vector4d x0 = root * z;
        error.du_m_s[0] = x0(2);
        error.dv_m_s[0] = x0(3);
        steps.fill(error.du_m_s, error.dv_m_s, rng);
        TrajectoryPoint s = start;
        s.lon_deg += x0(0) / metres_per_degree_lon(start.lat_deg, start.altitude_m);
        s.lat_deg += x0(1) / metres_per_degree_lat(start.lat_deg, start.altitude_m);
        const FloatWindErrorField field(atmosphere, launch_time_s + start.time_s, error);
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
