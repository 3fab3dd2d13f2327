#include "report/dispersion_output.hpp"

#include "core/datetime.hpp"
#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "report/coastline.hpp"
#include "report/gnuplot.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace bdisp::report {

namespace {
double sd(double var) { return std::sqrt(std::max(var, 0.0)); }

struct KmBox {
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    void add(double x, double y) {
        x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
    /// Grown by `frac` of the larger side on every side, so that the map is not cut at the data.
    KmBox grown(double frac) const {
        const double m = frac * std::max({x1 - x0, y1 - y0, 1.0});
        return {x0 - m, x1 + m, y0 - m, y1 + m};
    }
};

/// The GSHHG shorelines within `box` (km east and north of lat0, lon0) as one broken series under
/// the map, and the gnuplot ranges that hold the box. When the coastline files are missing the map
/// says so in a label rather than leaving the sea and the land alike.
void add_coastlines(Figure& f, double lat0, double lon0, const KmBox& box) {
    f.extra_commands.push_back(fmt::format("set xrange [{:.3f}:{:.3f}]", box.x0, box.x1));
    f.extra_commands.push_back(fmt::format("set yrange [{:.3f}:{:.3f}]", box.y0, box.y1));
    const double dlat = 1.0 / (metres_per_degree_lat(lat0) / 1000.0),
                 dlon = 1.0 / (metres_per_degree_lon(lat0) / 1000.0);
    const LonLatBox ll{lon0 + box.x0 * dlon, lon0 + box.x1 * dlon, lat0 + box.y0 * dlat, lat0 + box.y1 * dlat};
    std::vector<Polyline> lines;
    try {
        lines = coastlines(ll, coastline_resolution_for(ll));
    } catch (const DataError& e) {
        f.extra_commands.push_back(fmt::format("set label 'no coastlines: {}' at graph 0.01,0.02 left front font ',8'",
                                               std::string(e.what()).substr(0, 90)));
        return;
    }
    Series coast{"coastline (GSHHG)", {}, {}, "lines", "lw 1.5 lc rgb '#a6761d'"};
    for (const auto& line : lines) {
        for (const auto& [lon, lat] : line) {
            const auto [e, n] = east_north_m(lat0, lon0, lat, lon);
            coast.x.push_back(e / 1000.0);
            coast.y.push_back(n / 1000.0);
        }
        coast.x.push_back(std::nan(""));
        coast.y.push_back(0.0);
    }
    if (!coast.x.empty()) f.series.insert(f.series.begin(), coast);
}

nlohmann::ordered_json ellipse_json(const model::Ellipse& e) {
    return {
        {"semi_major_m", e.semi_major_m}, {"semi_minor_m", e.semi_minor_m}, {"azimuth_deg", e.azimuth_deg}, {"k", e.k}};
}
}  // namespace

nlohmann::ordered_json mixture_json(const model::MixtureEllipse& m) {
    return {{"n_nodes", m.n_nodes},
            {"n_covariance_nodes", m.n_covariance_nodes},
            {"n_components", m.components.size()},
            {"mean_east_m", m.mean_east_m},
            {"mean_north_m", m.mean_north_m},
            {"sigma_east_m", m.sigma_east_m()},
            {"sigma_north_m", m.sigma_north_m()},
            {"cov_east_north_m2", m.cov_east_north_m2},
            {"correlation", m.correlation()},
            {"centre_lat_deg", m.centre_lat_deg},
            {"centre_lon_deg", m.centre_lon_deg},
            {"ellipse", ellipse_json(m.ellipse)},
            {"probability", m.probability},
            {"probability_error", m.probability_error},
            {"lincov_ellipse_probability", m.lincov_ellipse_probability},
            {"covariance_held_m", m.covariance_held_m}};
}

std::pair<double, double> east_north_m(double lat0, double lon0, double lat, double lon) {
    const double dlon = std::remainder(lon - lon0, 360.0);
    return {dlon * metres_per_degree_lon(lat0), (lat - lat0) * metres_per_degree_lat(lat0)};
}

std::string sigma_csv(const model::DispersionResult& r) {
    std::string s =
        "altitude_m,time_s,lat_deg,lon_deg,sigma_east_m,sigma_north_m,cov_east_north_m2,"
        "sigma_east_wind_m,sigma_east_p_m,sigma_east_t_m,sigma_east_gas_m,"
        "sigma_north_wind_m,sigma_north_p_m,sigma_north_t_m,sigma_north_gas_m,"
        "cov_en_wind_m2,cov_en_p_m2,cov_en_t_m2,cov_en_gas_m2,sigma_lon_deg,sigma_lat_deg,"
        "sigma_east_p05_m,sigma_east_p95_m,sigma_north_p05_m,sigma_north_p95_m\n";
    for (const auto& row : r.rows) {
        const auto& t = row.terms;
        s += fmt::format(
            "{:.2f},{:.2f},{:.7f},{:.7f},{:.3f},{:.3f},{:.6g},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},"
            "{:.3f},{:.6g},{:.6g},{:.6g},{:.6g},{:.7g},{:.7g}",
            row.altitude_m, row.time_s, row.lat_deg, row.lon_deg, row.sigma_east_m(), row.sigma_north_m(),
            t.cov_east_north_m2(), sd(t.east_wind), sd(t.east_p), sd(t.east_t), sd(t.east_m), sd(t.north_wind),
            sd(t.north_p), sd(t.north_t), sd(t.north_m), t.cross_wind, t.cross_p, t.cross_t, t.cross_m,
            row.sigma_lon_deg, row.sigma_lat_deg);
        if (row.sigma_band_m) {
            const auto& b = *row.sigma_band_m;
            s += fmt::format(",{:.3f},{:.3f},{:.3f},{:.3f}\n", b[0], b[1], b[2], b[3]);
        } else {
            s += ",,,,\n";
        }
    }
    return s;
}

nlohmann::ordered_json summary_json(const model::DispersionResult& r, const nlohmann::ordered_json& context) {
    nlohmann::ordered_json j = context;
    j["ellipse_kind"] = r.ellipse_kind;
    j["k"] = r.k;
    j["probability"] = r.probability;
    if (!r.note.empty()) j["note"] = r.note;
    if (!r.mixture_note.empty()) j["gas_mass_mixture_note"] = r.mixture_note;
    j["rows"] = nlohmann::ordered_json::array();
    for (const auto& e : r.ellipses) {
        const auto& t = e.row.terms;
        j["rows"].push_back(
            {{"altitude_m", e.row.altitude_m},
             {"time_s", e.row.time_s},
             {"lat_deg", e.row.lat_deg},
             {"lon_deg", e.row.lon_deg},
             {"sigma_east_m", e.row.sigma_east_m()},
             {"sigma_north_m", e.row.sigma_north_m()},
             {"cov_east_north_m2", t.cov_east_north_m2()},
             {"correlation", e.row.correlation()},
             {"sigma_lon_deg", e.row.sigma_lon_deg},
             {"sigma_lat_deg", e.row.sigma_lat_deg},
             {"contributions_east_m",
              {{"wind", sd(t.east_wind)}, {"p", sd(t.east_p)}, {"t", sd(t.east_t)}, {"gas_mass", sd(t.east_m)}}},
             {"contributions_north_m",
              {{"wind", sd(t.north_wind)}, {"p", sd(t.north_p)}, {"t", sd(t.north_t)}, {"gas_mass", sd(t.north_m)}}},
             {"sigma_band_5_95_m",
              e.row.sigma_band_m
                  ? nlohmann::ordered_json{{"east", {(*e.row.sigma_band_m)[0], (*e.row.sigma_band_m)[1]}},
                                           {"north", {(*e.row.sigma_band_m)[2], (*e.row.sigma_band_m)[3]}}}
                  : nlohmann::ordered_json()},
             {"ellipse", ellipse_json(e.ellipse)},
             {"ellipse_covariance", ellipse_json(e.covariance)},
             {"ellipse_paper", ellipse_json(e.paper)},
             {"ellipse_wind_only", ellipse_json(e.wind_only)},
             {"gas_mass_mixture", e.mixture ? mixture_json(*e.mixture) : nlohmann::ordered_json()}});
    }
    return j;
}

std::vector<GeoPoint> ellipse_ring(const model::Ellipse& shape, double lat0_deg, double lon0_deg, double altitude_m,
                                   double east_m, double north_m, int n_points) {
    const double m_lat = metres_per_degree_lat(lat0_deg, altitude_m),
                 m_lon = metres_per_degree_lon(lat0_deg, altitude_m);
    std::vector<GeoPoint> ring;
    for (const auto& [east, north] : model::ellipse_outline(shape, n_points))
        ring.push_back({lat0_deg + (north_m + north) / m_lat, lon0_deg + (east_m + east) / m_lon, altitude_m});
    return ring;
}

std::vector<GeoPoint> ellipse_ring(const model::EllipseAtAltitude& e, const model::Ellipse& shape, int n_points) {
    return ellipse_ring(shape, e.row.lat_deg, e.row.lon_deg, e.row.altitude_m, 0.0, 0.0, n_points);
}

GeoFeature mixture_ellipse_feature(const model::MixtureEllipse& m, double lat0_deg, double lon0_deg, double altitude_m,
                                   std::string name) {
    GeoFeature f{GeoFeature::Kind::polygon,
                 std::move(name),
                 ellipse_ring(m.ellipse, lat0_deg, lon0_deg, altitude_m, m.mean_east_m, m.mean_north_m),
                 mixture_json(m),
                 {}};
    f.properties["altitude_m"] = altitude_m;
    f.properties["ellipse_kind"] = "gas-mass mixture";
    f.properties["semi_major_m"] = m.ellipse.semi_major_m;
    f.properties["semi_minor_m"] = m.ellipse.semi_minor_m;
    f.properties["azimuth_deg"] = m.ellipse.azimuth_deg;
    return f;
}

std::vector<GeoFeature> dispersion_features(const model::TrajectoryTable& t, const model::DispersionResult& r,
                                            std::optional<double> launch_utc_s) {
    std::vector<GeoFeature> f;
    GeoFeature track{GeoFeature::Kind::line, "predicted ascent", {}, {}, {}};
    for (std::size_t i = 0; i < t.size(); ++i) {
        track.points.push_back({t.lat_deg[i], t.lon_deg[i], t.altitude_m[i]});
        if (launch_utc_s) track.times_utc_s.push_back(*launch_utc_s + t.time_s[i]);
    }
    f.push_back(track);
    for (const auto& e : r.ellipses) {
        GeoFeature poly{
            GeoFeature::Kind::polygon,
            fmt::format("{} ellipse at {:.0f} m (P = {:.4g})", r.ellipse_kind, e.row.altitude_m, r.probability),
            ellipse_ring(e, e.ellipse),
            {},
            {}};
        poly.properties = {{"altitude_m", e.row.altitude_m},
                           {"probability", r.probability},
                           {"k", r.k},
                           {"ellipse_kind", r.ellipse_kind},
                           {"sigma_east_m", e.row.sigma_east_m()},
                           {"sigma_north_m", e.row.sigma_north_m()},
                           {"cov_east_north_m2", e.row.terms.cov_east_north_m2()},
                           {"semi_major_m", e.ellipse.semi_major_m},
                           {"semi_minor_m", e.ellipse.semi_minor_m},
                           {"azimuth_deg", e.ellipse.azimuth_deg}};
        f.push_back(poly);
        GeoFeature centre{GeoFeature::Kind::point,
                          fmt::format("predicted position at {:.0f} m", e.row.altitude_m),
                          {{e.row.lat_deg, e.row.lon_deg, e.row.altitude_m}},
                          {},
                          {}};
        centre.properties = {{"altitude_m", e.row.altitude_m}, {"time_s", e.row.time_s}};
        if (launch_utc_s) centre.properties["time_utc"] = format_iso8601_ms(*launch_utc_s + e.row.time_s);
        f.push_back(centre);
        if (e.mixture)  // the gas-mass mixture's ellipse, centred at the mixture mean (docs/dispersion.md)
            f.push_back(mixture_ellipse_feature(*e.mixture, e.row.lat_deg, e.row.lon_deg, e.row.altitude_m,
                                                fmt::format("gas-mass mixture ellipse at {:.0f} m (P = {:.4g})",
                                                            e.row.altitude_m, e.mixture->probability)));
    }
    return f;
}

void draw_sigma_figure(const model::DispersionResult& r, const std::string& context, const std::filesystem::path& out) {
    auto panel = [&](bool east) {
        Figure f;
        f.title = east ? "east position error" : "north position error";
        f.x_label = "standard deviation (km)";
        f.y_label = "altitude (km)";
        f.extra_commands = {"set key bottom right"};
        const char* names[5] = {"total", "wind", "pressure", "temperature", "gas mass"};
        const char* styles[5] = {"lw 3 lc rgb 'black'", "lw 2 lc rgb '#1f77b4'", "lw 2 lc rgb '#2ca02c'",
                                 "lw 2 lc rgb '#d62728'", "lw 2 dt 2 lc rgb '#9467bd'"};
        for (int k = 0; k < 5; ++k) {
            Series s{names[k], {}, {}, "lines", styles[k]};
            for (const auto& row : r.rows) {
                const auto& t = row.terms;
                const double v[5] = {east ? t.var_east_m2() : t.var_north_m2(), east ? t.east_wind : t.north_wind,
                                     east ? t.east_p : t.north_p, east ? t.east_t : t.north_t,
                                     east ? t.east_m : t.north_m};
                s.x.push_back(sd(v[k]) / 1000.0);
                s.y.push_back(row.altitude_m / 1000.0);
            }
            f.series.push_back(s);
        }
        // The 5-95% band of the total under the uncertainty of the fitted R0 and Z.
        for (int b = 0; b < 2; ++b) {
            Series s{b == 0 ? "total, 5-95% of R0, Z" : "", {}, {}, "lines", "lw 1 dt 3 lc rgb 'black'"};
            for (const auto& row : r.rows)
                if (row.sigma_band_m) {
                    s.x.push_back((*row.sigma_band_m)[(east ? 0 : 2) + b] / 1000.0);
                    s.y.push_back(row.altitude_m / 1000.0);
                }
            if (!s.x.empty()) f.series.push_back(s);
        }
        return f;
    };
    draw({panel(true), panel(false)}, Layout{1, 2, context + ": position error of the ascent, " + r.method, 1200, 600},
         out);
}

void draw_dispersion_map(const model::TrajectoryTable& t, const model::DispersionResult& r,
                         const std::vector<std::vector<std::pair<double, double>>>& points, const std::string& title,
                         const std::filesystem::path& out) {
    Figure f;
    f.title = title;
    f.x_label = "east of launch (km)";
    f.y_label = "north of launch (km)";
    f.equal_axes = true;
    f.width_px = 1000;
    f.height_px = 800;
    f.extra_commands = {"set key below horizontal maxrows 2"};
    const double lat0 = t.lat_deg.front(), lon0 = t.lon_deg.front();
    Series track{"predicted ascent", {}, {}, "lines", "lw 2 lc rgb 'black'"};
    for (std::size_t i = 0; i < t.size(); ++i) {
        const auto [e, n] = east_north_m(lat0, lon0, t.lat_deg[i], t.lon_deg[i]);
        track.x.push_back(e / 1000.0);
        track.y.push_back(n / 1000.0);
    }
    f.series.push_back(track);
    KmBox box;
    for (std::size_t i = 0; i < track.x.size(); ++i) box.add(track.x[i], track.y[i]);
    for (std::size_t k = 0; k < r.ellipses.size(); ++k) {
        const auto& el = r.ellipses[k];
        const auto [ce, cn] = east_north_m(lat0, lon0, el.row.lat_deg, el.row.lon_deg);
        const bool first = k == 0;
        if (k < points.size() && !points[k].empty()) {
            Series p{first ? "Monte Carlo positions" : "", {}, {}, "points", "pt 7 ps 0.4 lc rgb '#888888'"};
            for (const auto& [e, n] : points[k])
                p.x.push_back(e / 1000.0), p.y.push_back(n / 1000.0), box.add(e / 1000.0, n / 1000.0);
            f.series.push_back(p);
        }
        const std::pair<const model::Ellipse*, const char*> shapes[3] = {{&el.covariance, "lw 2 lc rgb '#d62728'"},
                                                                         {&el.paper, "lw 2 dt 2 lc rgb '#1f77b4'"},
                                                                         {&el.wind_only, "lw 1 dt 3 lc rgb '#2ca02c'"}};
        const char* names[3] = {"covariance ellipse", "paper ellipse", "wind-only ellipse"};
        double label_x = -1e300, label_y = 0.0;  // the east-most point of the widest ring: the label goes beside it
        for (int s = 0; s < 3; ++s) {
            Series ring{first ? names[s] : "", {}, {}, "lines", shapes[s].second};
            auto outline = model::ellipse_outline(*shapes[s].first, 90);
            outline.push_back(outline.front());
            for (const auto& [e, n] : outline) {
                const double x = (ce + e) / 1000.0, y = (cn + n) / 1000.0;
                ring.x.push_back(x), ring.y.push_back(y), box.add(x, y);
                if (x > label_x) label_x = x, label_y = y;
            }
            f.series.push_back(ring);
        }
        f.extra_commands.push_back(
            fmt::format("set label '{:g} km' at {:.3f},{:.3f} left offset 0.6,0 front textcolor rgb '#d62728'",
                        std::round(el.row.altitude_m / 100.0) / 10.0, label_x, label_y));
    }
    f.series.push_back(Series{"launch", {0.0}, {0.0}, "points", "pt 9 ps 2.2 lc rgb '#1a9641'"});
    const KmBox view = box.grown(0.08);
    add_coastlines(f, lat0, lon0, view);
    // Equal axes: give the canvas the data's aspect so that the map fills it.
    if (view.x1 > view.x0 && view.y1 > view.y0)
        f.height_px =
            static_cast<int>(std::clamp(260.0 + 820.0 * (view.y1 - view.y0) / (view.x1 - view.x0), 480.0, 1100.0));
    draw(f, out);
}

}  // namespace bdisp::report

#include "model/monte_carlo.hpp"

namespace bdisp::report {

std::string monte_carlo_points_csv(const model::MonteCarloResult& mc, const std::vector<double>& altitudes_m) {
    std::string s = "run,altitude_m,lat_deg,lon_deg,east_m,north_m,gas_mass_error_kg,reached,stop_altitude_m,event\n";
    for (std::size_t i = 0; i < mc.runs.size(); ++i) {
        const model::MonteCarloRun& run = mc.runs[i];
        for (std::size_t k = 0; k < altitudes_m.size(); ++k) {
            const auto& p = run.lat_lon_deg[k];
            if (!p) continue;
            const auto [lat0, lon0] = mc.nominal_lat_lon_deg[k];
            const double east = std::remainder(p->second - lon0, 360.0) * metres_per_degree_lon(lat0, altitudes_m[k]);
            const double north = (p->first - lat0) * metres_per_degree_lat(lat0, altitudes_m[k]);
            const bool reached = k < run.reached.size() && run.reached[k];
            const double stop = k < run.stop_altitude_m.size() ? run.stop_altitude_m[k] : altitudes_m[k];
            s += fmt::format("{},{:.1f},{:.7f},{:.7f},{:.2f},{:.2f},{:.4f},{},{:.1f},altitude\n", i, altitudes_m[k],
                             p->first, p->second, east, north, run.gas_mass_error_kg, reached ? 1 : 0, stop);
        }
        // The float times: altitude_m the nominal's float altitude, reached 1 at float (0 still ascending),
        // stop_altitude_m where the run is then; offsets from the nominal's drift.
        for (std::size_t k = 0; k < mc.nominal_float.size() && k < run.float_lat_lon_deg.size(); ++k) {
            const auto& p = run.float_lat_lon_deg[k];
            if (!p) continue;
            const model::TrajectoryPoint& n = mc.nominal_float[k];
            const double east =
                std::remainder(p->second - n.lon_deg, 360.0) * metres_per_degree_lon(n.lat_deg, n.altitude_m);
            const double north = (p->first - n.lat_deg) * metres_per_degree_lat(n.lat_deg, n.altitude_m);
            s += fmt::format("{},{:.1f},{:.7f},{:.7f},{:.2f},{:.2f},{:.4f},{},{:.1f},{}\n", i, n.altitude_m, p->first,
                             p->second, east, north, run.gas_mass_error_kg, run.float_drifting[k] ? 1 : 0,
                             run.float_point_altitude_m[k], float_event_name(mc.float_rows[k].after_float_s));
        }
    }
    return s;
}

std::string float_event_name(double after_float_s) {
    const double h = after_float_s / 3600.0;
    return std::abs(h - std::round(h)) < 1e-9 ? fmt::format("float+{:.0f}h", h)
                                              : fmt::format("float+{:g}s", after_float_s);
}

void draw_monte_carlo(const model::MonteCarloResult& mc, const model::DispersionResult& nominal,
                      const std::string& context, const std::filesystem::path& out) {
    std::vector<Figure> panels;
    for (std::size_t k = 0; k < mc.rows.size(); ++k) {
        const auto& row = mc.rows[k];
        const auto& el = nominal.ellipses[k];
        Figure f;
        f.title = fmt::format("{:.0f} km: {:.1f}% inside (paper {:.1f}%, wind-only {:.1f}%)", row.altitude_m / 1000.0,
                              100 * row.inside_frac, 100 * row.inside_frac_paper, 100 * row.inside_frac_wind_only);
        f.x_label = "east of the predicted position (km)";
        f.y_label = "north (km)";
        f.equal_axes = true;
        f.extra_commands = {"set key below"};
        Series pts{"Monte Carlo", {}, {}, "points", "pt 7 ps 0.35 lc rgb '#777777'"};
        const auto [lat0, lon0] = mc.nominal_lat_lon_deg[k];
        for (const auto& run : mc.runs) {
            if (!run.lat_lon_deg[k]) continue;
            pts.x.push_back(std::remainder(run.lat_lon_deg[k]->second - lon0, 360.0) *
                            metres_per_degree_lon(lat0, row.altitude_m) / 1000.0);
            pts.y.push_back((run.lat_lon_deg[k]->first - lat0) * metres_per_degree_lat(lat0, row.altitude_m) / 1000.0);
        }
        f.series.push_back(pts);
        const std::pair<const model::Ellipse*, std::pair<const char*, const char*>> shapes[3] = {
            {&el.covariance, {"covariance ellipse", "lw 2 lc rgb '#d62728'"}},
            {&el.paper, {"paper ellipse", "lw 2 dt 2 lc rgb '#1f77b4'"}},
            {&el.wind_only, {"wind-only ellipse", "lw 2 dt 3 lc rgb '#2ca02c'"}}};
        for (const auto& [shape, style] : shapes) {
            Series ring{style.first, {}, {}, "lines", style.second};
            auto outline = model::ellipse_outline(*shape, 120);
            outline.push_back(outline.front());
            for (const auto& [e, n] : outline) ring.x.push_back(e / 1000.0), ring.y.push_back(n / 1000.0);
            f.series.push_back(ring);
        }
        KmBox box;
        for (const auto& ser : f.series)
            for (std::size_t i = 0; i < ser.x.size(); ++i) box.add(ser.x[i], ser.y[i]);
        add_coastlines(f, lat0, lon0, box.grown(0.08));
        panels.push_back(f);
    }
    const int n = static_cast<int>(panels.size());
    draw(panels,
         Layout{1, n,
                fmt::format("{}: Monte Carlo check of the analytic dispersion ({} runs, P = {:.4g})", context,
                            mc.runs.size(), nominal.probability),
                // at least 900 px: one panel's 600 would cut the title (the launch time and lead) at both ends
                std::clamp(600 * n, 900, 1800), 640},
         out);
}

}  // namespace bdisp::report
