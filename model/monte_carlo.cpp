#include "model/monte_carlo.hpp"

#include "core/constants.hpp"
#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "model/float_drift.hpp"
#include "model/float_monte_carlo.hpp"
#include "model/target_area.hpp"
#include "model/verification.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <thread>

namespace bdisp::model {

AtmosphereSample ErrorDrawField::at(double lat_deg, double lon_deg, double altitude_m, double time_s) const {
    AtmosphereSample s = m_base.at(lat_deg, lon_deg, altitude_m, time_s);
    const auto e = m_draw.at(m_draw.axis == ErrorAxis::altitude ? altitude_m : time_s - m_launch_time_s);
    const double p = s.pressure_pa + e.dp_pa, t = s.temperature_k + e.dt_k;
    if (!(p > 0.0) || !(t > 0.0))
        throw DataError(fmt::format("a drawn error makes the air impossible at {:.0f} m (p = {:.1f} Pa, T = {:.1f} K)",
                                    altitude_m, p, t));
    s.density_kg_m3 *= (p / s.pressure_pa) * (s.temperature_k / t);
    s.pressure_pa = p;
    s.temperature_k = t;
    s.u_m_s += e.du_m_s;
    s.v_m_s += e.dv_m_s;
    return s;
}

FieldKinks ErrorDrawField::kinks() const noexcept {
    FieldKinks k;
    if (m_draw.axis == ErrorAxis::altitude) {
        k.altitude_m = m_draw.coordinate;
    } else {
        k.time_s = m_draw.coordinate;
        k.time_offset_s = m_launch_time_s;
    }
    return k;
}

namespace {

// The flight with output exactly at the asked altitudes and where it stops: at the highest altitude, or
// with `to_float` at its float.
Trajectory fly(const AscentSimulator& base, const Balloon& balloon, const AtmosphereField& atmosphere,
               double launch_time_s, const std::vector<double>& altitudes_m, bool to_float) {
    SimulationOptions o = base.options();
    o.output_altitudes_m = altitudes_m;
    if (to_float)
        o.to_altitude_m.reset();
    else
        o.to_altitude_m = altitudes_m.back();
    o.output_stop_point = true;
    return AscentSimulator(balloon, o).run(atmosphere, launch_time_s);
}

// The positions of a flight `t` at the asked altitudes.
std::vector<std::optional<std::pair<double, double>>> positions_at(const Trajectory& t,
                                                                   const std::vector<double>& altitudes_m,
                                                                   std::vector<bool>& reached,
                                                                   std::vector<double>& stop_altitude_m,
                                                                   std::string& failure) {
    std::vector<std::optional<std::pair<double, double>>> out(altitudes_m.size());
    reached.assign(altitudes_m.size(), false);
    stop_altitude_m.assign(altitudes_m.size(), 0.0);
    std::size_t k = 0;
    for (const auto& p : t.points) {
        while (k < altitudes_m.size() && altitudes_m[k] < p.altitude_m - 1e-6) ++k;
        if (k < altitudes_m.size() && std::abs(p.altitude_m - altitudes_m[k]) <= 1e-6) {
            out[k] = {{p.lat_deg, p.lon_deg}};
            reached[k] = true;
            stop_altitude_m[k] = p.altitude_m;
        }
    }
    // Below the altitudes it did not reach, a run is where it stopped (float, or an early end).
    if (!t.points.empty())
        for (std::size_t i = 0; i < altitudes_m.size(); ++i)
            if (!reached[i]) {
                out[i] = {{t.points.back().lat_deg, t.points.back().lon_deg}};
                stop_altitude_m[i] = t.points.back().altitude_m;
            }
    if (!t.complete && !t.reached_target) failure = t.stop_reason;
    return out;
}

// The ascent's position at `time_s` since launch (before its float entry), by flying it again with an
// output every time_s: the simulator's dense output there, exact to its tolerance. nullopt when the
// flight ended before.
std::optional<TrajectoryPoint> ascent_point_at(const AscentSimulator& base, const Balloon& balloon,
                                               const AtmosphereField& atmosphere, double launch_time_s, double time_s) {
    SimulationOptions o = base.options();
    o.output_altitudes_m.clear();
    o.to_altitude_m.reset();
    o.output_dt_s = time_s;
    const Trajectory t = AscentSimulator(balloon, o).run(atmosphere, launch_time_s);
    for (const auto& p : t.points)
        if (std::abs(p.time_s - time_s) <= 1e-6) return p;
    return std::nullopt;
}

// The drift at float from `start` (its time since launch) to each of `times_s` (since launch, increasing,
// each >= start.time_s): drift_at_float with an output every step, then from the last output at or before
// a time the rest of one step, so that the RK4 steps stay on the wind error's grid from the start.
std::vector<TrajectoryPoint> drift_to(const AtmosphereField& field, double launch_time_s, const TrajectoryPoint& start,
                                      const std::vector<double>& times_s, double step_s) {
    std::vector<TrajectoryPoint> out;
    if (times_s.empty()) return out;
    std::vector<TrajectoryPoint> grid{start};
    const std::vector<TrajectoryPoint> d =
        drift_at_float(field, launch_time_s, start, times_s.back() - start.time_s, step_s, step_s);
    grid.insert(grid.end(), d.begin(), d.end());
    std::size_t g = 0;
    for (const double t : times_s) {
        while (g + 1 < grid.size() && grid[g + 1].time_s <= t + 1e-9) ++g;
        if (std::abs(grid[g].time_s - t) <= 1e-9) {
            out.push_back(grid[g]);
        } else {
            const std::vector<TrajectoryPoint> rest =
                drift_at_float(field, launch_time_s, grid[g], t - grid[g].time_s, step_s, step_s);
            out.push_back(rest.back());
        }
    }
    return out;
}

// The run's float part: its positions at the float times (since launch) `times_s`.
void fly_float(const AscentSimulator& simulator, const Balloon& balloon, const AtmosphereField& forecast,
               const ErrorDrawField& ascent_field, const ErrorDraw& draw, const Trajectory& ascent,
               double launch_time_s, const MonteCarloFloatOptions& f, const FloatWindErrorSteps& steps,
               const std::vector<double>& times_s, std::uint64_t seed, std::int64_t index, MonteCarloRun& run) {
    run.float_lat_lon_deg.assign(times_s.size(), std::nullopt);
    run.float_drifting.assign(times_s.size(), false);
    run.float_point_altitude_m.assign(times_s.size(), 0.0);
    if (ascent.points.empty()) return;
    const TrajectoryPoint& last = ascent.points.back();
    run.reached_float = ascent.reached_float;
    // Still ascending (or stopped, when it never floats) at a time before its last point: its ascent there.
    std::vector<double> drift_times;
    for (std::size_t k = 0; k < times_s.size(); ++k) {
        if (times_s[k] < last.time_s) {
            if (const auto p = ascent_point_at(simulator, balloon, ascent_field, launch_time_s, times_s[k])) {
                run.float_lat_lon_deg[k] = {{p->lat_deg, p->lon_deg}};
                run.float_point_altitude_m[k] = p->altitude_m;
            }
        } else if (ascent.reached_float) {
            drift_times.push_back(times_s[k]);
        }
    }
    if (!ascent.reached_float) return;
    run.float_entry_time_s = last.time_s;
    run.float_altitude_m = last.altitude_m;
    run.float_entry_lat_lon_deg = {last.lat_deg, last.lon_deg};
    // Continuity: the wind error at entry is the drawn ascent error where the balloon is when it floats.
    const ErrorDraw::Values e0 = draw.at(draw.axis == ErrorAxis::altitude ? last.altitude_m : last.time_s);
    run.float_entry_du_m_s = e0.du_m_s;
    run.float_entry_dv_m_s = e0.dv_m_s;
    if (drift_times.empty()) return;
    const auto n = static_cast<std::size_t>(std::ceil((drift_times.back() - last.time_s) / f.step_s - 1e-9)) + 1;
    const FloatWindErrorDraw error = draw_float_wind_error(steps, e0.du_m_s, e0.dv_m_s, n, seed, index);
    const FloatWindErrorField field(forecast, launch_time_s + last.time_s, error);
    try {
        const std::vector<TrajectoryPoint> at = drift_to(field, launch_time_s, last, drift_times, f.step_s);
        for (std::size_t k = times_s.size() - drift_times.size(), j = 0; j < at.size(); ++k, ++j) {
            run.float_lat_lon_deg[k] = {{at[j].lat_deg, at[j].lon_deg}};
            run.float_drifting[k] = true;
            run.float_point_altitude_m[k] = at[j].altitude_m;
        }
    } catch (const DataError& e) {
        run.failure = e.what();
    }
}

// The offsets (m, tangent plane at the nominal's point) of every run with a position at float time k.
std::vector<std::pair<double, double>> float_offsets_m(const MonteCarloResult& r, std::size_t k) {
    const TrajectoryPoint& n = r.nominal_float[k];
    std::vector<std::pair<double, double>> out;
    for (const auto& run : r.runs)
        if (k < run.float_lat_lon_deg.size() && run.float_lat_lon_deg[k]) {
            const auto [lat, lon] = *run.float_lat_lon_deg[k];
            out.emplace_back(std::remainder(lon - n.lon_deg, 360.0) * metres_per_degree_lon(n.lat_deg, n.altitude_m),
                             (lat - n.lat_deg) * metres_per_degree_lat(n.lat_deg, n.altitude_m));
        }
    return out;
}

FloatCoverageRow float_coverage_row(const MonteCarloResult& r, std::size_t k, double after_float_s) {
    FloatCoverageRow c;
    c.time_s = r.nominal_float[k].time_s;
    c.after_float_s = after_float_s;
    for (const auto& run : r.runs) {
        ++c.n_runs;
        if (k >= run.float_lat_lon_deg.size() || !run.float_lat_lon_deg[k])
            ++c.n_failed;
        else if (run.float_drifting[k])
            ++c.n_floating;
        else
            ++c.n_ascending;
    }
    const auto offsets = float_offsets_m(r, k);
    if (offsets.empty()) return c;
    const double n = static_cast<double>(offsets.size());
    double se = 0, sn = 0, see = 0, snn = 0;
    for (const auto& [e, no] : offsets) {
        se += e;
        sn += no;
        see += e * e;
        snn += no * no;
    }
    c.sample_mean_east_m = se / n;
    c.sample_mean_north_m = sn / n;
    c.sample_sigma_east_m = std::sqrt(see / n);
    c.sample_sigma_north_m = std::sqrt(snn / n);
    if (offsets.size() < 2) return c;
    double cee = 0, cnn = 0, cen = 0;
    for (const auto& [e, no] : offsets) {
        cee += (e - c.sample_mean_east_m) * (e - c.sample_mean_east_m);
        cnn += (no - c.sample_mean_north_m) * (no - c.sample_mean_north_m);
        cen += (e - c.sample_mean_east_m) * (no - c.sample_mean_north_m);
    }
    c.sample_std_east_m = std::sqrt(cee / (n - 1.0));
    c.sample_std_north_m = std::sqrt(cnn / (n - 1.0));
    c.sample_correlation = cee > 0.0 && cnn > 0.0 ? cen / std::sqrt(cee * cnn) : 0.0;
    return c;
}

}  // namespace

MonteCarloResult run_monte_carlo(const AscentSimulator& simulator, const AtmosphereField& forecast,
                                 double launch_time_s, const PropagationModels& models, const DispersionResult& nominal,
                                 const MonteCarloOptions& o) {
    DispersionResult copy;
    return run_monte_carlo(
        simulator, forecast, launch_time_s, models, [&nominal] { return nominal; }, copy, o);
}

MonteCarloResult run_monte_carlo(const AscentSimulator& simulator, const AtmosphereField& forecast,
                                 double launch_time_s, const PropagationModels& models,
                                 const std::function<DispersionResult()>& analytic, DispersionResult& nominal,
                                 const MonteCarloOptions& o) {
    if (o.runs < 1) throw DataError(fmt::format("the Monte Carlo needs at least one run, not {}", o.runs));
    if (o.altitudes_m.empty()) throw DataError("the Monte Carlo needs at least one altitude for its positions");
    const MonteCarloFloatOptions* const fo = o.float_phase ? &*o.float_phase : nullptr;
    if (fo && (fo->after_float_s.empty() || !(fo->after_float_s.front() > 0.0) ||
               !std::is_sorted(fo->after_float_s.begin(), fo->after_float_s.end()) || !(fo->step_s > 0.0)))
        throw DataError("the Monte Carlo's float phase needs increasing times after float > 0 s and a positive step");
    const std::optional<FloatWindErrorSteps> float_steps =
        fo ? std::optional<FloatWindErrorSteps>(std::in_place, fo->model, fo->step_s) : std::nullopt;
    MonteCarloResult r;
    std::string failure;
    std::vector<bool> nominal_reached;
    std::vector<double> nominal_stop;
    const Trajectory nominal_flight =
        fly(simulator, simulator.balloon(), forecast, launch_time_s, o.altitudes_m, fo != nullptr);
    const auto nominal_positions = positions_at(nominal_flight, o.altitudes_m, nominal_reached, nominal_stop, failure);
    for (std::size_t k = 0; k < o.altitudes_m.size(); ++k) {
        if (!nominal_reached[k])
            throw DataError(fmt::format("the nominal ascent does not reach {:.0f} m ({})", o.altitudes_m[k], failure));
        r.nominal_lat_lon_deg.push_back(*nominal_positions[k]);
    }
    // The float times since launch: after the nominal's float entry; the nominal's drift there.
    std::vector<double> float_times_s;
    double draw_top_m = o.altitudes_m.back() + 1000.0;
    if (fo) {
        if (!nominal_flight.reached_float)
            throw DataError(fmt::format("the nominal ascent does not reach float ({})", nominal_flight.stop_reason));
        r.nominal_float_start = nominal_flight.points.back();
        for (const double a : fo->after_float_s) float_times_s.push_back(r.nominal_float_start->time_s + a);
        r.nominal_float = drift_to(forecast, launch_time_s, *r.nominal_float_start, float_times_s, fo->step_s);
        // The draws reach above every run's float (constant beyond their top; a run floats within a few
        // hundred metres of the nominal).
        draw_top_m = std::max(draw_top_m, r.nominal_float_start->altitude_m + 3000.0);
    }
    // The nominal ascent's samples, for the time-axis draws.
    std::vector<double> nominal_time, nominal_vz;
    if (o.axis == ErrorAxis::time) {
        const Trajectory t = simulator.run(forecast, launch_time_s);
        for (const auto& p : t.points)
            if (nominal_time.empty() || p.time_s > nominal_time.back()) {
                nominal_time.push_back(p.time_s);
                nominal_vz.push_back(p.v_up_m_s);
            }
    }
    r.runs.resize(static_cast<std::size_t>(o.runs));
    std::atomic<int> next{0};
    std::mutex mutex;
    int n_done = 0;  // under mutex
    std::exception_ptr error;
    auto worker = [&]() {
        try {
            for (int i = next++; i < o.runs; i = next++) {
                const ErrorDraw draw =
                    o.axis == ErrorAxis::altitude
                        ? draw_errors_along_altitude(models, simulator.balloon().launch_altitude_m - 100.0, draw_top_m,
                                                     o.draw_step_m, o.seed, i)
                        : draw_errors_along_time(models, nominal_time, nominal_vz, o.seed, i);
                Balloon b = simulator.balloon();
                b.gas_mass_kg += draw.dm_kg;
                const ErrorDrawField field(forecast, draw, launch_time_s);
                MonteCarloRun& run = r.runs[static_cast<std::size_t>(i)];
                run.gas_mass_error_kg = draw.dm_kg;
                try {
                    const Trajectory flight = fly(simulator, b, field, launch_time_s, o.altitudes_m, fo != nullptr);
                    run.lat_lon_deg =
                        positions_at(flight, o.altitudes_m, run.reached, run.stop_altitude_m, run.failure);
                    if (fo)
                        fly_float(simulator, b, forecast, field, draw, flight, launch_time_s, *fo, *float_steps,
                                  float_times_s, o.seed, i, run);
                } catch (const DataError& e) {
                    run.float_lat_lon_deg.assign(float_times_s.size(), std::nullopt);
                    run.float_drifting.assign(float_times_s.size(), false);
                    run.float_point_altitude_m.assign(float_times_s.size(), 0.0);
                    run.lat_lon_deg.assign(o.altitudes_m.size(), std::nullopt);
                    run.reached.assign(o.altitudes_m.size(), false);
                    run.stop_altitude_m.assign(o.altitudes_m.size(), 0.0);
                    run.failure = e.what();
                }
                if (o.on_progress) {
                    std::lock_guard<std::mutex> lock(mutex);
                    o.on_progress(++n_done, o.runs);
                }
            }
        } catch (...) {
            std::lock_guard<std::mutex> lock(mutex);
            if (!error) error = std::current_exception();
            next = o.runs;
        }
    };
    const int n_threads = std::max(1, std::min(o.threads, o.runs));
    {
        std::vector<std::jthread> threads;  // joined at the end of this block, on every path
        for (int t = 1; t < n_threads; ++t) threads.emplace_back(worker);
        try {
            nominal = analytic();
            if (nominal.ellipses.size() != o.altitudes_m.size())
                throw DataError("the Monte Carlo needs the analytic ellipses at the same altitudes as its positions");
        } catch (...) {
            next = o.runs;  // the other threads finish the run they fly and stop
            throw;
        }
        worker();
    }
    if (error) std::rethrow_exception(error);

    for (std::size_t k = 0; k < o.altitudes_m.size(); ++k) {
        const auto& el = nominal.ellipses[k];
        CoverageRow c;
        c.altitude_m = o.altitudes_m[k];
        c.analytic_sigma_east_m = el.row.sigma_east_m();
        c.analytic_sigma_north_m = el.row.sigma_north_m();
        c.analytic_correlation = el.row.correlation();
        const auto [lat0, lon0] = r.nominal_lat_lon_deg[k];
        const Ellipse cov3 = covariance_ellipse(el.row.terms.var_east_m2(), el.row.terms.var_north_m2(),
                                                el.row.terms.cov_east_north_m2(), 3.0);
        const Ellipse paper3 = axis_aligned_ellipse(el.row.sigma_east_m(), el.row.sigma_north_m(), 3.0);
        // The mixture ellipse's centre (the mixture mean) from this nominal position.
        const double mixture_east = el.mixture ? std::remainder(el.mixture->centre_lon_deg - lon0, 360.0) *
                                                     metres_per_degree_lon(lat0, c.altitude_m)
                                               : 0.0;
        const double mixture_north =
            el.mixture ? (el.mixture->centre_lat_deg - lat0) * metres_per_degree_lat(lat0, c.altitude_m) : 0.0;
        double see = 0, snn = 0, sen = 0, se = 0, sn = 0;
        int in = 0, in_paper = 0, in_wind = 0, in3 = 0, in_paper3 = 0, in_mixture = 0;
        // The rule: every run counts. One that stopped below the altitude is evaluated where it
        // stopped, against the ellipse of the altitude; one without a position counts outside.
        for (const auto& run : r.runs) {
            ++c.n_runs;
            if (!run.lat_lon_deg[k]) {
                ++c.n_failed;
                continue;
            }
            if (run.reached[k])
                ++c.n_reached;
            else
                ++c.n_short;
            const auto [lat, lon] = *run.lat_lon_deg[k];
            const double east = std::remainder(lon - lon0, 360.0) * metres_per_degree_lon(lat0, c.altitude_m);
            const double north = (lat - lat0) * metres_per_degree_lat(lat0, c.altitude_m);
            see += east * east;
            snn += north * north;
            sen += east * north;
            se += east;
            sn += north;
            in += inside(el.covariance, east, north) ? 1 : 0;
            in_paper += inside(el.paper, east, north) ? 1 : 0;
            in_wind += inside(el.wind_only, east, north) ? 1 : 0;
            in3 += inside(cov3, east, north) ? 1 : 0;
            in_paper3 += inside(paper3, east, north) ? 1 : 0;
            if (el.mixture)
                in_mixture += inside(el.mixture->ellipse, east - mixture_east, north - mixture_north) ? 1 : 0;
        }
        if (c.n_runs > 0) {
            const double n = c.n_runs;
            c.inside_frac = in / n;
            c.inside_frac_paper = in_paper / n;
            c.inside_frac_wind_only = in_wind / n;
            c.inside_frac_3sigma = in3 / n;
            c.inside_frac_paper_3sigma = in_paper3 / n;
            if (el.mixture) c.inside_frac_mixture = in_mixture / n;
        }
        if (c.n_runs - c.n_failed > 0) {
            const double n = c.n_runs - c.n_failed;
            c.sample_sigma_east_m = std::sqrt(see / n);
            c.sample_sigma_north_m = std::sqrt(snn / n);
            c.sample_mean_east_m = se / n;
            c.sample_mean_north_m = sn / n;
            c.sample_correlation = sen / std::sqrt(see * snn);
        }
        r.rows.push_back(c);
    }
    for (std::size_t k = 0; k < float_times_s.size(); ++k)
        r.float_rows.push_back(float_coverage_row(r, k, fo->after_float_s[k]));
    return r;
}

namespace {

// The fraction n_inside / n_runs with its exact 95% interval, and the analytic probability of the Gaussian
// (var_*) about (lat0, lon0) at altitude_m, the mixture's where `mixture` has components.
void fill_target_coverage(TargetCoverage& c, const TargetArea& area, double lat0_deg, double lon0_deg,
                          double altitude_m, double var_east_m2, double var_north_m2, double cov_east_north_m2,
                          const std::optional<MixtureEllipse>& mixture) {
    c.inside_frac = c.n_runs > 0 ? static_cast<double>(c.n_inside) / static_cast<double>(c.n_runs) : 0.0;
    c.interval_95 = c.n_runs > 0 ? binomial_interval(c.n_inside, c.n_runs, 0.95) : std::array<double, 2>{0.0, 1.0};
    const ProbabilityEstimate p =
        probability_inside(area, lat0_deg, lon0_deg, altitude_m, var_east_m2, var_north_m2, cov_east_north_m2);
    c.probability = c.probability_gaussian = p.probability;
    c.probability_error = c.probability_gaussian_error = p.error_bound;
    if (mixture && !mixture->components.empty()) {
        const ProbabilityEstimate pm = mixture_probability_inside(area, *mixture, lat0_deg, lon0_deg, altitude_m);
        c.probability = pm.probability;
        c.probability_error = pm.error_bound;
        c.method = "mixture";
    }
}

}  // namespace

std::vector<TargetCoverage> target_coverage(const MonteCarloResult& mc, const DispersionResult& nominal,
                                            const TargetArea& area) {
    if (nominal.ellipses.size() != mc.rows.size())
        throw DataError(fmt::format("the Monte Carlo has {} altitudes, the dispersion {}", mc.rows.size(),
                                    nominal.ellipses.size()));
    std::vector<TargetCoverage> out;
    for (std::size_t k = 0; k < nominal.ellipses.size(); ++k) {
        const DispersionRow& row = nominal.ellipses[k].row;
        TargetCoverage c;
        c.altitude_m = mc.rows[k].altitude_m;
        c.n_runs = static_cast<long>(mc.runs.size());
        // A run is inside only where it reached the altitude: one that floated or stopped below it is
        // never at that altitude over the area (the coverage, which checks the ellipse, takes it where
        // it stopped instead).
        for (const auto& run : mc.runs) {
            const bool reached = k < run.reached.size() && run.reached[k];
            if (reached) ++c.n_reached;
            if (reached && k < run.lat_lon_deg.size() && run.lat_lon_deg[k] &&
                contains(area, run.lat_lon_deg[k]->first, run.lat_lon_deg[k]->second))
                ++c.n_inside;
        }
        fill_target_coverage(c, area, row.lat_deg, row.lon_deg, row.altitude_m, row.terms.var_east_m2(),
                             row.terms.var_north_m2(), row.terms.cov_east_north_m2(), nominal.ellipses[k].mixture);
        out.push_back(c);
    }
    return out;
}

std::vector<TargetCoverage> float_target_coverage(const MonteCarloResult& mc,
                                                  const std::vector<FloatAnalyticRow>& analytic,
                                                  const TargetArea& area) {
    if (!analytic.empty() && analytic.size() != mc.float_rows.size())
        throw DataError(fmt::format("the Monte Carlo has {} float times, the analytic float rows {}",
                                    mc.float_rows.size(), analytic.size()));
    std::vector<TargetCoverage> out;
    for (std::size_t k = 0; k < mc.float_rows.size(); ++k) {
        TargetCoverage c;
        c.altitude_m = mc.nominal_float[k].altitude_m;
        c.n_runs = static_cast<long>(mc.runs.size());
        // Every run with a position at that time counts where it is (at float, or still ascending).
        for (const auto& run : mc.runs)
            if (k < run.float_lat_lon_deg.size() && run.float_lat_lon_deg[k]) {
                ++c.n_reached;
                if (contains(area, run.float_lat_lon_deg[k]->first, run.float_lat_lon_deg[k]->second)) ++c.n_inside;
            }
        if (analytic.empty()) {
            c.inside_frac = c.n_runs > 0 ? static_cast<double>(c.n_inside) / static_cast<double>(c.n_runs) : 0.0;
            c.interval_95 =
                c.n_runs > 0 ? binomial_interval(c.n_inside, c.n_runs, 0.95) : std::array<double, 2>{0.0, 1.0};
            c.method.clear();
        } else {
            const FloatAnalyticRow& a = analytic[k];
            fill_target_coverage(c, area, a.lat_deg, a.lon_deg, a.altitude_m, a.var_east_m2, a.var_north_m2,
                                 a.cov_east_north_m2, a.mixture);
        }
        out.push_back(c);
    }
    return out;
}

}  // namespace bdisp::model
