#include "model/monte_carlo.hpp"

#include "core/constants.hpp"
#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "model/target_area.hpp"
#include "model/verification.hpp"

#include <fmt/core.h>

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

// Positions at the asked altitudes, by simulating with output exactly there.
std::vector<std::optional<std::pair<double, double>>> positions_at(
    const AscentSimulator& base, const Balloon& balloon, const AtmosphereField& atmosphere, double launch_time_s,
    const std::vector<double>& altitudes_m, std::vector<bool>& reached, std::vector<double>& stop_altitude_m,
    std::string& failure) {
    SimulationOptions o = base.options();
    o.output_altitudes_m = altitudes_m;
    o.to_altitude_m = altitudes_m.back();
    o.output_stop_point = true;
    const AscentSimulator sim(balloon, o);
    const Trajectory t = sim.run(atmosphere, launch_time_s);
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
    MonteCarloResult r;
    std::string failure;
    std::vector<bool> nominal_reached;
    std::vector<double> nominal_stop;
    const auto nominal_positions = positions_at(simulator, simulator.balloon(), forecast, launch_time_s, o.altitudes_m,
                                                nominal_reached, nominal_stop, failure);
    for (std::size_t k = 0; k < o.altitudes_m.size(); ++k) {
        if (!nominal_reached[k])
            throw DataError(fmt::format("the nominal ascent does not reach {:.0f} m ({})", o.altitudes_m[k], failure));
        r.nominal_lat_lon_deg.push_back(*nominal_positions[k]);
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
                        ? draw_errors_along_altitude(models, simulator.balloon().launch_altitude_m - 100.0,
                                                     o.altitudes_m.back() + 1000.0, o.draw_step_m, o.seed, i)
                        : draw_errors_along_time(models, nominal_time, nominal_vz, o.seed, i);
                Balloon b = simulator.balloon();
                b.gas_mass_kg += draw.dm_kg;
                const ErrorDrawField field(forecast, draw, launch_time_s);
                MonteCarloRun& run = r.runs[static_cast<std::size_t>(i)];
                run.gas_mass_error_kg = draw.dm_kg;
                try {
                    run.lat_lon_deg = positions_at(simulator, b, field, launch_time_s, o.altitudes_m, run.reached,
                                                   run.stop_altitude_m, run.failure);
                } catch (const DataError& e) {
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
    return r;
}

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
        c.inside_frac = c.n_runs > 0 ? static_cast<double>(c.n_inside) / static_cast<double>(c.n_runs) : 0.0;
        c.interval_95 = c.n_runs > 0 ? binomial_interval(c.n_inside, c.n_runs, 0.95) : std::array<double, 2>{0.0, 1.0};
        const ProbabilityEstimate p =
            probability_inside(area, row.lat_deg, row.lon_deg, row.altitude_m, row.terms.var_east_m2(),
                               row.terms.var_north_m2(), row.terms.cov_east_north_m2());
        c.probability = c.probability_gaussian = p.probability;
        c.probability_error = c.probability_gaussian_error = p.error_bound;
        if (const auto& m = nominal.ellipses[k].mixture; m && !m->components.empty()) {
            const ProbabilityEstimate pm =
                mixture_probability_inside(area, *m, row.lat_deg, row.lon_deg, row.altitude_m);
            c.probability = pm.probability;
            c.probability_error = pm.error_bound;
            c.method = "mixture";
        }
        out.push_back(c);
    }
    return out;
}

}  // namespace bdisp::model
