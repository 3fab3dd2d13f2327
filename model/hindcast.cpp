#include "model/hindcast.hpp"

#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "model/ascent_simulator.hpp"
#include "model/atmosphere_field.hpp"
#include "model/dispersion.hpp"
#include "model/lincov.hpp"
#include "model/profile_extension.hpp"
#include "model/sensitivity.hpp"

#include <fmt/core.h>

#include <cmath>

namespace bdisp::model {
namespace {

struct Position {
    double time_s, lat_deg, lon_deg;
};

// Where the ascent first passes `altitude_m`, linear between samples; false when it does not.
bool position_at(const Trajectory& t, double altitude_m, Position& out) {
    const auto& p = t.points;
    for (std::size_t i = 1; i < p.size(); ++i) {
        if (p[i].altitude_m < p[i - 1].altitude_m) break;  // the ascent is over
        if (p[i].altitude_m >= altitude_m && p[i - 1].altitude_m <= altitude_m) {
            const double dz = p[i].altitude_m - p[i - 1].altitude_m;
            const double f = dz > 0.0 ? (altitude_m - p[i - 1].altitude_m) / dz : 0.0;
            out = {p[i - 1].time_s + f * (p[i].time_s - p[i - 1].time_s),
                   p[i - 1].lat_deg + f * (p[i].lat_deg - p[i - 1].lat_deg),
                   p[i - 1].lon_deg + f * (p[i].lon_deg - p[i - 1].lon_deg)};
            return true;
        }
    }
    return false;
}

double ascent_top_m(const Trajectory& t) {
    double top = t.points.empty() ? 0.0 : t.points.front().altitude_m;
    for (std::size_t i = 1; i < t.points.size() && t.points[i].altitude_m >= t.points[i - 1].altitude_m; ++i)
        top = t.points[i].altitude_m;
    return top;
}

// "altitude(s) 30000, 35000 m not reached by both ascents (forecast top ..., truth top ...); altitude(s) ...".
std::string left_out_note(const HindcastResult& r) {
    std::string note;
    for (const char* reason : {not_reached_by_both, above_rising_part, above_lincov}) {
        std::string list;
        for (const LeftOutAltitude& l : r.left_out)
            if (l.reason == reason) list += fmt::format("{}{:g}", list.empty() ? "" : ", ", l.altitude_m);
        if (list.empty()) continue;
        note += fmt::format("{}altitude(s) {} m {}", note.empty() ? "" : "; ", list, reason);
        if (reason == not_reached_by_both)
            note += fmt::format(" (forecast top {:.0f} m, truth top {:.0f} m)", r.top_forecast_m, r.top_truth_m);
    }
    return note;
}

HindcastResult fly_both(const Balloon& balloon, std::vector<SiteProfile> forecast, std::vector<SiteProfile> truth,
                        UtcSeconds launch_time, PropagationModels models, const std::vector<double>& altitudes_m,
                        HindcastMethod method) {
    if (forecast.empty() || truth.empty()) throw DataError("a hindcast needs forecast and analysis profiles");
    for (auto& p : forecast) extend_profile_down(p, balloon.launch_altitude_m);
    for (auto& p : truth) extend_profile_down(p, balloon.launch_altitude_m);
    const ProfileAtmosphereField fc(std::move(forecast));
    const ProfileAtmosphereField an(std::move(truth));
    SimulationOptions so;  // to float
    // Every 10 s (~60 m of ascent): the positions at each altitude, and the quadrature of the paper's Eq. (10),
    // whose kernel has a cusp at z1 = z2: at 60 s samples it held 6% less variance at 10 km (docs/verification.md).
    so.output_dt_s = 10.0;
    const AscentSimulator sim(balloon, so);
    const double t0 = static_cast<double>(launch_time);
    const Trajectory tf = sim.run(fc, t0);
    const Trajectory ta = sim.run(an, t0);

    HindcastResult out;
    out.top_forecast_m = ascent_top_m(tf);
    out.top_truth_m = ascent_top_m(ta);
    // Every asked altitude not verified goes to out.left_out with its reason (fly_hindcast words them).
    std::vector<double> wanted;
    for (double z : altitudes_m) {
        // compute_dispersion asks for altitudes strictly inside the forecast's ascent.
        if (z < out.top_forecast_m - 1.0 && z <= out.top_truth_m && z > balloon.launch_altitude_m)
            wanted.push_back(z);
        else
            out.left_out.push_back({z, not_reached_by_both});
    }
    if (wanted.empty()) return out;

    // The predicted covariance from the forecast flight, as `bdisp disperse` computes it (no gas-mass term).
    models.sigma_gas_mass_kg = 0.0;
    // Eq. (10) on the forecast flight with the sensitivities given.
    const auto eq10_rows = [&](bool analytic, std::vector<double>& at) -> std::vector<DispersionRow> {
        std::vector<Sensitivity> sens;
        if (analytic) {
            const double tropopause = wmo_tropopause_m(fc, balloon.launch_lat_deg, balloon.launch_lon_deg, t0,
                                                       balloon.launch_altitude_m, 40000.0);
            sens = analytic_sensitivities(balloon, tf.points, std::isnan(tropopause) ? INFINITY : tropopause);
        } else {
            sens = numeric_sensitivities(sim, fc, t0, tf.points);
        }
        const TrajectoryTable table = to_table(tf.points, sens);
        // compute_dispersion takes altitudes inside its rows (the rising part with sensitivities).
        const RowRange rows = dispersion_rows(table);
        const double top_m = rows.size() > 1 ? table.altitude_m[rows.last - 1] : 0.0;
        std::vector<double> inside;
        for (double z : at)
            if (z < top_m)
                inside.push_back(z);
            else
                out.left_out.push_back({z, above_rising_part});
        at = inside;
        if (at.empty()) return {};
        DispersionOptions dopt;
        dopt.altitudes_m = at;
        std::vector<DispersionRow> r;
        for (const auto& e : compute_dispersion(table, models, dopt).ellipses) r.push_back(e.row);
        return r;
    };
    // The paper's ellipse first (Eq. 10, its analytic sensitivities): every kind of ellipse is then
    // evaluated on the same altitudes.
    std::vector<double> paper_at = wanted;
    const std::vector<DispersionRow> paper_rows = eq10_rows(true, paper_at);
    wanted = paper_at;
    if (wanted.empty()) return out;
    std::vector<DispersionRow> rows;
    if (method == HindcastMethod::lincov) {
        const LinCovPlan plan(sim, fc, t0);
        LinCovResult l = plan.propagate(models);
        // LinCov's rows end where its linearisation does (float, or the envelope at its design volume).
        const double top_m = l.rows.empty() ? 0.0 : l.rows.back().altitude_m;
        std::vector<double> inside;
        for (double z : wanted)
            if (z <= top_m)
                inside.push_back(z);
            else
                out.left_out.push_back({z, above_lincov});
        wanted = inside;
        if (wanted.empty()) return out;
        DispersionOptions dopt;
        dopt.altitudes_m = wanted;
        for (const auto& e : dispersion_from_rows(std::move(l.rows), dopt, std::move(l.note)).ellipses)
            rows.push_back(e.row);
    } else if (method == HindcastMethod::eq10_analytic) {
        rows = paper_rows;
    } else {
        rows = eq10_rows(false, wanted);
        if (wanted.empty()) return out;
    }

    for (std::size_t i = 0; i < wanted.size(); ++i) {
        Position pf{}, pa{};
        if (!position_at(tf, wanted[i], pf) || !position_at(ta, wanted[i], pa)) {
            out.left_out.push_back({wanted[i], not_reached_by_both});
            continue;
        }
        HindcastAltitude r;
        r.altitude_m = wanted[i];
        r.time_forecast_s = pf.time_s;
        r.time_truth_s = pa.time_s;
        // Degrees to metres with the radii of the simulator's Eq. (1) at the forecast point and altitude.
        r.east_m = (pa.lon_deg - pf.lon_deg) * metres_per_degree_lon(pf.lat_deg, wanted[i]);
        r.north_m = (pa.lat_deg - pf.lat_deg) * metres_per_degree_lat(pf.lat_deg, wanted[i]);
        const PositionErrorTerms& t = rows[i].terms;
        r.covariance = {t.var_east_m2(), t.var_north_m2(), t.cov_east_north_m2()};
        r.wind_only = {t.east_wind, t.north_wind, 0.0};
        for (std::size_t k = 0; k < paper_at.size(); ++k)
            if (paper_at[k] == wanted[i])
                r.paper = {paper_rows[k].terms.var_east_m2(), paper_rows[k].terms.var_north_m2(), 0.0};
        out.rows.push_back(r);
    }
    return out;
}

}  // namespace

HindcastResult fly_hindcast(const Balloon& balloon, std::vector<SiteProfile> forecast, std::vector<SiteProfile> truth,
                            UtcSeconds launch_time, PropagationModels models, const std::vector<double>& altitudes_m,
                            HindcastMethod method) {
    HindcastResult r =
        fly_both(balloon, std::move(forecast), std::move(truth), launch_time, std::move(models), altitudes_m, method);
    r.note = left_out_note(r);
    return r;
}

}  // namespace bdisp::model
