#include "model/dispersion.hpp"

#include "core/error.hpp"
#include "core/geodesy.hpp"

#include <fmt/core.h>

#include <cmath>

namespace bdisp::model {

double DispersionRow::sigma_east_m() const { return std::sqrt(std::max(terms.var_east_m2(), 0.0)); }
double DispersionRow::sigma_north_m() const { return std::sqrt(std::max(terms.var_north_m2(), 0.0)); }
double DispersionRow::correlation() const {
    const double d = sigma_east_m() * sigma_north_m();
    return d > 0 ? terms.cov_east_north_m2() / d : 0.0;
}

namespace {

PositionErrorTerms lerp(const PositionErrorTerms& a, const PositionErrorTerms& b, double f) {
    auto l = [f](double x, double y) { return x + f * (y - x); };
    return {l(a.east_wind, b.east_wind),   l(a.east_p, b.east_p),   l(a.east_t, b.east_t),   l(a.east_m, b.east_m),
            l(a.north_wind, b.north_wind), l(a.north_p, b.north_p), l(a.north_t, b.north_t), l(a.north_m, b.north_m),
            l(a.cross_wind, b.cross_wind), l(a.cross_p, b.cross_p), l(a.cross_t, b.cross_t), l(a.cross_m, b.cross_m)};
}

void set_degrees(DispersionRow& r) {
    r.sigma_lon_deg = r.sigma_east_m() / metres_per_degree_lon(r.lat_deg, r.altitude_m);
    r.sigma_lat_deg = r.sigma_north_m() / metres_per_degree_lat(r.lat_deg, r.altitude_m);
}

}  // namespace

DispersionResult dispersion_from_rows(std::vector<DispersionRow> rows, const DispersionOptions& o, std::string note) {
    DispersionResult out;
    out.k = o.sigma_multiplier ? *o.sigma_multiplier : ellipse_scale_for_probability(o.probability);
    if (!(out.k > 0.0))
        throw DataError(fmt::format("the ellipse scale k (standard deviations) must be > 0, not {}", out.k));
    out.probability = 1.0 - std::exp(-0.5 * out.k * out.k);
    out.ellipse_kind = o.ellipse == EllipseKind::covariance ? "covariance" : "paper";
    const std::size_t n = rows.size();
    if (n < 2) throw DataError("the dispersion needs at least two ascending rows");
    out.rows = std::move(rows);
    out.n_rows_used = n;
    out.note = std::move(note);
    while (out.note.size() >= 2 && out.note.compare(out.note.size() - 2, 2, "; ") == 0)
        out.note.resize(out.note.size() - 2);
    for (DispersionRow& r : out.rows) set_degrees(r);
    std::vector<double> wanted = o.altitudes_m;
    if (wanted.empty()) wanted.push_back(out.rows.back().altitude_m);
    for (double h : wanted) {
        if (h < out.rows.front().altitude_m || h > out.rows.back().altitude_m)
            throw DataError(fmt::format("altitude {:.0f} m is outside the ascent ({:.0f} to {:.0f} m)", h,
                                        out.rows.front().altitude_m, out.rows.back().altitude_m));
        std::size_t i = 1;
        while (i + 1 < n && out.rows[i].altitude_m < h) ++i;
        const DispersionRow& lo = out.rows[i - 1];
        const DispersionRow& hi = out.rows[i];
        const double f = (h - lo.altitude_m) / (hi.altitude_m - lo.altitude_m);
        EllipseAtAltitude e;
        e.row.altitude_m = h;
        e.row.time_s = lo.time_s + f * (hi.time_s - lo.time_s);
        e.row.lat_deg = lo.lat_deg + f * (hi.lat_deg - lo.lat_deg);
        e.row.lon_deg = lo.lon_deg + f * (hi.lon_deg - lo.lon_deg);
        e.row.terms = lerp(lo.terms, hi.terms, f);
        if (lo.sigma_band_m && hi.sigma_band_m) {
            std::array<double, 4> band{};
            for (std::size_t b = 0; b < 4; ++b)
                band[b] = (*lo.sigma_band_m)[b] + f * ((*hi.sigma_band_m)[b] - (*lo.sigma_band_m)[b]);
            e.row.sigma_band_m = band;
        }
        set_degrees(e.row);
        const auto& tm = e.row.terms;
        e.covariance = covariance_ellipse(tm.var_east_m2(), tm.var_north_m2(), tm.cov_east_north_m2(), out.k);
        e.paper = axis_aligned_ellipse(e.row.sigma_east_m(), e.row.sigma_north_m(), out.k);
        e.wind_only = axis_aligned_ellipse(std::sqrt(tm.east_wind), std::sqrt(tm.north_wind), out.k);
        e.ellipse = o.ellipse == EllipseKind::covariance ? e.covariance : e.paper;
        out.ellipses.push_back(e);
    }
    return out;
}

namespace {

bool has_sensitivities_at(const TrajectoryTable& t, std::size_t i) {
    return !std::isnan(t.dvz_dp[i]) && !std::isnan(t.dvz_dt[i]) && !std::isnan(t.dvz_dm[i]);
}

}  // namespace

RowRange dispersion_rows(const TrajectoryTable& t, bool* cut_at_nan) {
    // Sensitivities may be missing (NaN): the steady-state ones (Eqs. 11-18) where the balloon
    // decelerates into float, the numeric ones in the first layer above launch. Trailing missing
    // rows end the ascent; leading ones take the first value found, gaps are interpolated linearly
    // (compute_dispersion).
    RowRange range = ascending_rows(t);
    std::size_t last_valid = range.last;
    while (last_valid > range.first && !has_sensitivities_at(t, last_valid - 1)) --last_valid;
    if (cut_at_nan) *cut_at_nan = last_valid < range.last;
    range.last = last_valid;
    return range;
}

DispersionResult compute_dispersion(const TrajectoryTable& t, const PropagationModels& models,
                                    const DispersionOptions& o) {
    if (!t.has_sensitivities())
        throw DataError(
            "the trajectory has no dvz_dp, dvz_dt, dvz_dm columns: the balloon description is "
            "needed to compute them");
    std::string note;
    bool cut_at_nan = false;
    const RowRange range = dispersion_rows(t, &cut_at_nan);
    auto has = [&t](std::size_t i) { return has_sensitivities_at(t, i); };
    const std::size_t n = range.size();
    if (n < 2)
        throw DataError(
            "the trajectory does not ascend with sensitivities: no two consecutive rows with v_up_m_s > 0, "
            "rising altitude and dvz_dp, dvz_dt, dvz_dm");
    std::vector<double> dp(t.dvz_dp.begin() + static_cast<std::ptrdiff_t>(range.first),
                           t.dvz_dp.begin() + static_cast<std::ptrdiff_t>(range.last));
    std::vector<double> dt(t.dvz_dt.begin() + static_cast<std::ptrdiff_t>(range.first),
                           t.dvz_dt.begin() + static_cast<std::ptrdiff_t>(range.last));
    std::vector<double> dm(t.dvz_dm.begin() + static_cast<std::ptrdiff_t>(range.first),
                           t.dvz_dm.begin() + static_cast<std::ptrdiff_t>(range.last));
    std::size_t n_filled = 0;
    {
        std::size_t prev = n;  // last valid index seen
        for (std::size_t i = 0; i < n; ++i) {
            if (has(range.first + i)) {
                if (prev == n && i > 0) {  // leading gap: constant
                    for (std::size_t j = 0; j < i; ++j) dp[j] = dp[i], dt[j] = dt[i], dm[j] = dm[i];
                    n_filled += i;
                } else if (prev != n && i > prev + 1) {  // interior gap: linear in altitude
                    const double z0 = t.altitude_m[range.first + prev], z1 = t.altitude_m[range.first + i];
                    for (std::size_t j = prev + 1; j < i; ++j) {
                        const double f = (t.altitude_m[range.first + j] - z0) / (z1 - z0);
                        dp[j] = dp[prev] + f * (dp[i] - dp[prev]);
                        dt[j] = dt[prev] + f * (dt[i] - dt[prev]);
                        dm[j] = dm[prev] + f * (dm[i] - dm[prev]);
                    }
                    n_filled += i - prev - 1;
                }
                prev = i;
            }
        }
    }
    if (n_filled > 0)
        note += fmt::format("{} row(s) without sensitivities took them from their neighbours; ", n_filled);
    if (range.first > 0)
        note +=
            fmt::format("the first {} row(s) have v_up_m_s <= 0 (launch from rest) and are not used; ", range.first);
    if (range.last < t.size())
        note += fmt::format(
            "the ascent is used up to {:.0f} m (row {} of {}); above it {}, so the {} rows after "
            "it are not used",
            t.altitude_m[range.last - 1], range.last, t.size(),
            cut_at_nan ? "the trajectory has no sensitivities (the deceleration into float)"
                       : "the balloon floats or descends and Eq. (10) needs Vz > 0",
            t.size() - range.last);
    auto take = [&range](const std::vector<double>& v) {
        return std::vector<double>(v.begin() + static_cast<std::ptrdiff_t>(range.first),
                                   v.begin() + static_cast<std::ptrdiff_t>(range.last));
    };
    AscentSamples a;
    a.altitude_m = take(t.altitude_m);
    a.v_east_m_s = take(t.v_east_m_s);
    a.v_north_m_s = take(t.v_north_m_s);
    a.v_up_m_s = take(t.v_up_m_s);
    a.dvz_dp = std::move(dp);
    a.dvz_dt = std::move(dt);
    a.dvz_dm = std::move(dm);
    const auto terms = propagate_errors(a, models, o.quadrature);
    std::vector<DispersionRow> rows(n);
    for (std::size_t i = 0; i < n; ++i) {
        DispersionRow& r = rows[i];
        const std::size_t j = range.first + i;
        r.altitude_m = t.altitude_m[j];
        r.time_s = t.time_s[j];
        r.lat_deg = t.lat_deg[j];
        r.lon_deg = t.lon_deg[j];
        r.terms = terms[i];
    }
    DispersionResult out = dispersion_from_rows(std::move(rows), o, note);
    out.n_rows_used = n;
    return out;
}

}  // namespace bdisp::model
