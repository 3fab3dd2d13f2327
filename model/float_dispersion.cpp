#include "model/float_dispersion.hpp"

#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "model/balloon.hpp"
#include "model/ellipse.hpp"
#include "model/float_drift.hpp"
#include "model/gas_mass_mixture.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace bdisp::model {
namespace {

constexpr double hour_s = 3600.0;

// The covariance of (E, N, du, dv) at the rows t_h = float_start_s + h hours (h = 1..n; element h - 1) from
// `entry` at entry_time_s, by the float model (exact, linear and time-invariant: only the elapsed time
// matters); nullopt at the rows before entry_time_s. Carried first to the float start (or, for an entry after
// it, to the first row at or after the entry), then by exact hourly steps: the same operations for every node,
// so a node with the nominal's entry has the nominal's covariances to the bit.
std::vector<std::optional<FloatState>> float_covariances(const FloatState& entry, double entry_time_s,
                                                         double float_start_s, int n, const FloatErrorModel& fm) {
    std::vector<std::optional<FloatState>> out(static_cast<std::size_t>(n));
    int k = 0;  // the row the carried state is at (0: the float start)
    if (entry_time_s > float_start_s) k = static_cast<int>(std::ceil((entry_time_s - float_start_s) / hour_s));
    if (k > n) return out;
    FloatState p = entry;
    if (const double gap_s = float_start_s + hour_s * k - entry_time_s; gap_s > 0.0) p = propagate_float(p, fm, gap_s);
    if (k > 0) out[static_cast<std::size_t>(k - 1)] = p;
    const FloatStep step = float_step(fm, hour_s);
    for (int h = k; h < n; ++h) {
        p = step.phi * p * step.phi.transpose() + step.q;
        out[static_cast<std::size_t>(h)] = p;
    }
    return out;
}

// (lat, lon, altitude) at time t_s on `points` (increasing time), linear in time between them; nullopt outside.
struct PlacedAt {
    double lat_deg, lon_deg, altitude_m;
};
std::optional<PlacedAt> position_at_time(const std::vector<TrajectoryPoint>& points, double t_s) {
    for (std::size_t i = 1; i < points.size(); ++i) {
        const TrajectoryPoint& a = points[i - 1];
        const TrajectoryPoint& b = points[i];
        if (a.time_s <= t_s && t_s <= b.time_s && b.time_s > a.time_s) {
            const double f = (t_s - a.time_s) / (b.time_s - a.time_s);
            return PlacedAt{a.lat_deg + f * (b.lat_deg - a.lat_deg),
                            a.lon_deg + f * std::remainder(b.lon_deg - a.lon_deg, 360.0),
                            a.altitude_m + f * (b.altitude_m - a.altitude_m)};
        }
    }
    return std::nullopt;
}

// One flown node through float: its ascent (to its own float), its float track at the rows it has floated by
// (element h - 1 for row h; nullopt before its float start), and for a covariance node its covariance at each
// row (nullopt while it is still in its linearised ascent).
struct FloatNode {
    double xi = 0.0;
    bool covariance = false;
    Balloon balloon;
    std::vector<TrajectoryPoint> ascent;
    double float_start_s = 0.0, entry_time_s = 0.0;
    std::vector<std::optional<TrajectoryPoint>> drift;
    std::string drift_left;  // why its drift has no point at the later rows (it left the field)
    std::vector<std::optional<FloatState>> cov;
};

// The node's float track at the rows t_h = nominal_float_start_s + h hours at or after its own float start
// `start`: drift_at_float to the first such row, then hour by hour. Where its drift leaves the field the rows
// after have no point and `left` says why.
std::vector<std::optional<TrajectoryPoint>> node_drift(const AtmosphereField& forecast, double launch_time_s,
                                                       const TrajectoryPoint& start, double nominal_float_start_s,
                                                       int n, std::string& left) {
    std::vector<std::optional<TrajectoryPoint>> out(static_cast<std::size_t>(n));
    int k = 1;  // the first row at or after the node's float start
    if (start.time_s > nominal_float_start_s + hour_s)
        k = static_cast<int>(std::ceil((start.time_s - nominal_float_start_s) / hour_s));
    TrajectoryPoint q = start;
    try {
        for (int h = k; h <= n; ++h) {
            const double d_s = nominal_float_start_s + hour_s * h - q.time_s;
            if (d_s > 1e-6) {
                q = drift_at_float(forecast, launch_time_s, q, d_s, d_s).back();
            } else {
                q.time_s = nominal_float_start_s + hour_s * h;
            }
            out[static_cast<std::size_t>(h - 1)] = q;
        }
    } catch (const DataError& e) {
        left = e.what();
    }
    return out;
}

}  // namespace

FloatDispersion float_dispersion(const AscentSimulator& simulator, const AtmosphereField& forecast,
                                 double launch_time_s, const PropagationModels& models,
                                 const FloatErrorModel& float_model, const FloatDispersionOptions& options,
                                 const LinCovPlan* nominal_plan) {
    const int n = options.float_hours;
    if (n < 1 || n > 240) throw DataError(fmt::format("the float phase needs 1 to 240 hours, not {}", n));
    if (!(options.probability > 0.0 && options.probability < 1.0))
        throw DataError(fmt::format("the probability of an ellipse must lie in (0, 1), not {}", options.probability));
    if (options.mixture.nodes < 0)
        throw DataError(fmt::format("the gas-mass mixture needs >= 0 nodes, not {}", options.mixture.nodes));
    std::optional<LinCovPlan> own;
    if (nominal_plan == nullptr) own.emplace(simulator, forecast, launch_time_s, options.lincov);
    const LinCovPlan& plan = nominal_plan != nullptr ? *nominal_plan : *own;
    LinCovResult l = plan.propagate(models);
    if (l.rows.size() < 2) throw DataError("the ascent is too short for a dispersion");
    // From the end of the linearised ascent, the wind error at the float altitude is Gauss-Markov in time
    // (docs/planning.md, "Float phase"), started from LinCov's covariance of (E, N, du, dv) there: the
    // wind-error states of the ascent are the wind error at float entry.
    if (!l.nominal.reached_float)
        throw DataError(fmt::format("the ascent does not reach float ({})", l.nominal.stop_reason));
    FloatDispersion out;
    const TrajectoryPoint& float_start = l.nominal.points.back();
    const double t0_s = float_start.time_s;
    // Where the nominal's drift leaves the field, the rows before it are kept: the most whole hours it drifts
    // inside (drift_at_float fails for every longer drift once it fails for one; its first hours are those of
    // the whole drift, the same steps from the same start), and drift_end says why the later rows are missing.
    try {
        out.drift = drift_at_float(forecast, launch_time_s, float_start, n * hour_s, hour_s);
    } catch (const DataError& e) {
        int inside = 0, outside = n;  // drifts of `inside` hours stay in the field, of `outside` hours leave it
        while (outside - inside > 1) {
            const int mid = (inside + outside) / 2;
            try {
                (void)drift_at_float(forecast, launch_time_s, float_start, mid * hour_s, hour_s);
                inside = mid;
            } catch (const DataError&) {
                outside = mid;
            }
        }
        if (inside == 0) throw;
        out.drift = drift_at_float(forecast, launch_time_s, float_start, inside * hour_s, hour_s);
        out.drift_end = fmt::format("the float rows end after {} h of the {} asked: {}", inside, n, e.what());
    }
    if (!l.end_position_wind_cov)
        throw DataError("the linearised ascent ends without a row at its last point (no float entry state)");
    out.entry = *l.end_position_wind_cov;
    out.entry_time_s = l.rows.back().time_s;
    out.note = l.note;
    // The entry is at the last linearised row, which the nominal reaches a few minutes before the float
    // criterion (Vz 1 against 0.1 m/s) where its float track starts: the float model carries it over that gap,
    // so each row's covariance is at the row's time. Without the entry's position-wind cross-covariance (the
    // earlier simplification), for comparison.
    FloatState no_cross = FloatState::Zero();
    no_cross.topLeftCorner<2, 2>() = out.entry.topLeftCorner<2, 2>();
    no_cross(2, 2) = float_model.r0_u_m2_s2;
    no_cross(3, 3) = float_model.r0_v_m2_s2;
    no_cross(2, 3) = no_cross(3, 2) = float_model.corr_uv * std::sqrt(float_model.r0_u_m2_s2 * float_model.r0_v_m2_s2);
    const std::vector<std::optional<FloatState>> p =
        float_covariances(out.entry, out.entry_time_s, t0_s, n, float_model);
    const std::vector<std::optional<FloatState>> p0 =
        float_covariances(no_cross, out.entry_time_s, t0_s, n, float_model);
    for (std::size_t h = 0; h < out.drift.size(); ++h) {
        FloatRow r;
        r.point = out.drift[h];
        r.time_s = r.point.time_s;
        r.cov_m2 = p[h]->topLeftCorner<2, 2>();
        r.sigma_east_zero_entry_cross_m = std::sqrt((*p0[h])(0, 0));
        r.sigma_north_zero_entry_cross_m = std::sqrt((*p0[h])(1, 1));
        out.rows.push_back(r);
    }
    out.ascent = std::move(l.nominal);
    if (options.mixture.nodes == 0) return out;

    // The gas-mass mixture through float: every node flies its whole ascent to its own float.
    const double sigma_m = models.sigma_gas_mass_kg;
    const std::vector<double> xi_flown = gas_mass_flight_nodes(sigma_m > 0.0 ? std::max(options.mixture.nodes, 3) : 1);
    const bool one = xi_flown.size() == 1;
    const std::size_t stride =
        one ? 1
            : (xi_flown.size() - 1) /
                  static_cast<std::size_t>(
                      gas_mass_covariance_count(static_cast<int>(xi_flown.size()), options.mixture.covariance_nodes) -
                      1);
    PropagationModels atmospheric = models;
    atmospheric.sigma_gas_mass_kg = 0.0;
    SimulationOptions plain_options = simulator.options();
    plain_options.output_dt_s = options.lincov.step_s;
    plain_options.output_altitudes_m.clear();
    plain_options.output_stop_point = false;
    std::vector<FloatNode> nodes;
    std::string failed;  // why no row has a mixture
    for (std::size_t j = 0; j < xi_flown.size() && failed.empty(); ++j) {
        FloatNode node;
        node.xi = xi_flown[j];
        node.covariance = j % stride == 0;
        Balloon& b = node.balloon;
        b = simulator.balloon();
        b.gas_mass_kg += sigma_m * node.xi;
        try {
            if (node.xi == 0.0) {
                // The nominal balloon: the nominal's plan, ascent and float track.
                const LinCovResult a = plan.propagate(atmospheric);
                if (!a.end_position_wind_cov)
                    throw DataError("its linearised ascent ends without a row at its last point");
                node.ascent = out.ascent.points;
                node.float_start_s = t0_s;
                node.entry_time_s = out.entry_time_s;
                for (const TrajectoryPoint& q : out.drift) node.drift.emplace_back(q);
                node.cov = float_covariances(*a.end_position_wind_cov, node.entry_time_s, t0_s, n, float_model);
            } else {
                Trajectory t;
                if (node.covariance) {
                    LinCovResult a =
                        LinCovPlan(AscentSimulator(b, simulator.options()), forecast, launch_time_s, options.lincov)
                            .propagate(atmospheric);
                    if (a.nominal.reached_float && (!a.end_position_wind_cov || a.rows.empty()))
                        throw DataError("its linearised ascent ends without a row at its last point");
                    if (a.nominal.reached_float) {
                        node.entry_time_s = a.rows.back().time_s;
                        node.cov = float_covariances(*a.end_position_wind_cov, node.entry_time_s, t0_s, n, float_model);
                    }
                    t = std::move(a.nominal);
                } else {
                    t = AscentSimulator(b, plain_options).run(forecast, launch_time_s);
                }
                if (!t.reached_float || t.points.empty())
                    throw DataError(fmt::format("it does not reach float ({})", t.stop_reason));
                node.float_start_s = t.points.back().time_s;
                node.drift = node_drift(forecast, launch_time_s, t.points.back(), t0_s, n, node.drift_left);
                node.ascent = std::move(t.points);
            }
        } catch (const DataError& e) {
            failed = fmt::format("the node xi = {:+.2f} (gas mass {:.2f} kg) cannot fly through float: {}", node.xi,
                                 b.gas_mass_kg, e.what());
            break;
        }
        nodes.push_back(std::move(node));
    }
    const double tail = one ? 0.0 : std::erfc(gas_mass_xi_max / std::numbers::sqrt2);
    const double k = ellipse_scale_for_probability(options.probability);
    out.mixture_note =
        one ? "gas-mass mixture through float: no gas-mass error, one node (the single Gaussian)"
            : fmt::format(
                  "gas-mass mixture through float: {} re-flown ascents at xi = {:+.2f} to {:+.2f} (sigma_M {:.3g} kg) "
                  "each to its own float, {} with LinCov of the atmospheric errors whose entry state the float model "
                  "carries to each row's time, each node's offset its own position at that time; offsets and "
                  "covariances interpolated (piecewise cubic, monotone) in xi and integrated over xi ~ N(0, 1) on a "
                  "fine grid (the weight {:.2g} beyond +-{:g} left out)",
                  xi_flown.size(), xi_flown.front(), xi_flown.back(), sigma_m, (xi_flown.size() - 1) / stride + 1, tail,
                  gas_mass_xi_max);
    if (!failed.empty()) {
        out.mixture_note += "; none at any row: " + failed;
        for (FloatRow& r : out.rows) r.mixture_missing = failed;
        return out;
    }
    for (std::size_t h = 0; h < out.rows.size(); ++h) {
        FloatRow& r = out.rows[h];
        const double lat0 = r.point.lat_deg, lon0 = r.point.lon_deg, alt = r.point.altitude_m;
        const double m_lon = metres_per_degree_lon(lat0, alt), m_lat = metres_per_degree_lat(lat0, alt);
        std::vector<PlaneGaussian> flown;
        std::vector<bool> has_covariance;
        std::vector<double> ascending;  // the covariance nodes still in their linearised ascent at the row's time
        for (const FloatNode& node : nodes) {
            std::optional<PlacedAt> pos;
            if (node.drift[h])
                pos = PlacedAt{node.drift[h]->lat_deg, node.drift[h]->lon_deg, node.drift[h]->altitude_m};
            else if (r.time_s <= node.float_start_s)
                pos = position_at_time(node.ascent, r.time_s);
            if (!pos) {
                r.mixture_missing = fmt::format("the node xi = {:+.2f} has no position at the row's time{}", node.xi,
                                                node.drift_left.empty() ? "" : ": " + node.drift_left);
                break;
            }
            PlaneGaussian c;
            c.mean_m = {std::remainder(pos->lon_deg - lon0, 360.0) * m_lon, (pos->lat_deg - lat0) * m_lat};
            bool covariance_here = node.covariance && node.cov[h].has_value();
            if (covariance_here) c.cov_m2 = node.cov[h]->topLeftCorner<2, 2>();
            if (node.covariance && !covariance_here) {
                // A covariance node still in its linearised ascent at the row's time (a light one, later into
                // float): its LinCov stopped where its ascent is at that time (to_altitude_m, an exact stop) ends
                // with a row there, whose entry state is the position at that fixed time.
                SimulationOptions so = simulator.options();
                so.to_altitude_m = pos->altitude_m;
                try {
                    const LinCovResult a =
                        LinCovPlan(AscentSimulator(node.balloon, so), forecast, launch_time_s, options.lincov)
                            .propagate(atmospheric);
                    if (a.end_position_wind_cov && !a.rows.empty() && std::abs(a.rows.back().time_s - r.time_s) < 1.0) {
                        c.cov_m2 = a.end_position_wind_cov->topLeftCorner<2, 2>();
                        covariance_here = true;
                    }
                } catch (const DataError&) {
                    // Its covariance is then the interpolant's, and the weight beyond says what that can move.
                }
                if (!covariance_here) ascending.push_back(node.xi);
            }
            flown.push_back(c);
            has_covariance.push_back(covariance_here);
        }
        if (!ascending.empty() && r.mixture_missing.empty()) {
            // The covariances are extrapolated only beyond the outermost nodes that have one: the components
            // there hold the normal weight outside [xi_a, xi_b], which bounds what this moves any probability.
            double xi_a = gas_mass_xi_max, xi_b = -gas_mass_xi_max;
            for (std::size_t i = 0; i < flown.size(); ++i)
                if (has_covariance[i]) {
                    xi_a = std::min(xi_a, xi_flown[i]);
                    xi_b = std::max(xi_b, xi_flown[i]);
                }
            const auto cdf = [](double x) { return 0.5 * std::erfc(-x / std::numbers::sqrt2); };
            r.covariance_extrapolated_weight = cdf(xi_a) - cdf(-gas_mass_xi_max) + cdf(gas_mass_xi_max) - cdf(xi_b);
            std::string list;
            for (const double x : ascending) list += fmt::format("{}{:+.2f}", list.empty() ? "" : ", ", x);
            out.mixture_note += fmt::format(
                "; at float+{}h the node(s) xi = {} are still in their linearised ascent and their LinCov stopped "
                "there has no row at the row's time: their covariances extrapolated in xi from xi = {:+.2f} .. "
                "{:+.2f} (the weight {:.2g} beyond, what this can move P)",
                h + 1, list, xi_a, xi_b, r.covariance_extrapolated_weight);
        }
        std::vector<PlaneGaussian> mixture;
        if (r.mixture_missing.empty()) {
            if (one) {
                flown.front().weight = 1.0;
                mixture = flown;
            } else {
                mixture = gas_mass_fine_mixture(xi_flown, flown, has_covariance, -gas_mass_xi_max, gas_mass_xi_max,
                                                r.mixture_missing);
            }
        }
        if (!r.mixture_missing.empty()) {
            out.mixture_note += fmt::format("; none at float+{}h: {}", h + 1, r.mixture_missing);
            continue;
        }
        r.mixture = gas_mass_mixture_ellipse(mixture, static_cast<int>(xi_flown.size()),
                                             static_cast<int>((xi_flown.size() - 1) / stride + 1), lat0, lon0, alt,
                                             r.cov_m2, k, options.probability, tail);
    }
    return out;
}

}  // namespace bdisp::model
