#include "report/dispersion_output.hpp"

#include "core/geodesy.hpp"
#include "report/gnuplot.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>

namespace bdisp::report {

namespace {
double sd(double var) { return std::sqrt(std::max(var, 0.0)); }

nlohmann::ordered_json ellipse_json(const model::Ellipse& e) {
    return {{"semi_major_m", e.semi_major_m}, {"semi_minor_m", e.semi_minor_m}, {"azimuth_deg", e.azimuth_deg}, {"k", e.k}};
}
}  // namespace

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
        s += fmt::format("{:.2f},{:.2f},{:.7f},{:.7f},{:.3f},{:.3f},{:.6g},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},"
                         "{:.3f},{:.6g},{:.6g},{:.6g},{:.6g},{:.7g},{:.7g}",
                         row.altitude_m, row.time_s, row.lat_deg, row.lon_deg, row.sigma_east_m(), row.sigma_north_m(),
                         t.cov_east_north_m2(), sd(t.east_wind), sd(t.east_p), sd(t.east_t), sd(t.east_m),
                         sd(t.north_wind), sd(t.north_p), sd(t.north_t), sd(t.north_m), t.cross_wind, t.cross_p,
                         t.cross_t, t.cross_m, row.sigma_lon_deg, row.sigma_lat_deg);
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
    j["rows"] = nlohmann::ordered_json::array();
    for (const auto& e : r.ellipses) {
        const auto& t = e.row.terms;
        j["rows"].push_back({{"altitude_m", e.row.altitude_m},
                             {"time_s", e.row.time_s},
                             {"lat_deg", e.row.lat_deg},
                             {"lon_deg", e.row.lon_deg},
                             {"sigma_east_m", e.row.sigma_east_m()},
                             {"sigma_north_m", e.row.sigma_north_m()},
                             {"cov_east_north_m2", t.cov_east_north_m2()},
                             {"correlation", e.row.correlation()},
                             {"sigma_lon_deg", e.row.sigma_lon_deg},
                             {"sigma_lat_deg", e.row.sigma_lat_deg},
                             {"contributions_east_m", {{"wind", sd(t.east_wind)}, {"p", sd(t.east_p)}, {"t", sd(t.east_t)}, {"gas_mass", sd(t.east_m)}}},
                             {"contributions_north_m", {{"wind", sd(t.north_wind)}, {"p", sd(t.north_p)}, {"t", sd(t.north_t)}, {"gas_mass", sd(t.north_m)}}},
                             {"sigma_band_5_95_m",
                              e.row.sigma_band_m
                                  ? nlohmann::ordered_json{{"east", {(*e.row.sigma_band_m)[0], (*e.row.sigma_band_m)[1]}},
                                                           {"north", {(*e.row.sigma_band_m)[2], (*e.row.sigma_band_m)[3]}}}
                                  : nlohmann::ordered_json()},
                             {"ellipse", ellipse_json(e.ellipse)},
                             {"ellipse_covariance", ellipse_json(e.covariance)},
                             {"ellipse_paper", ellipse_json(e.paper)},
                             {"ellipse_wind_only", ellipse_json(e.wind_only)}});
    }
    return j;
}

std::vector<GeoPoint> ellipse_ring(const model::EllipseAtAltitude& e, const model::Ellipse& shape, int n_points) {
    std::vector<GeoPoint> ring;
    for (const auto& [east, north] : model::ellipse_outline(shape, n_points))
        ring.push_back({e.row.lat_deg + north / metres_per_degree_lat(e.row.lat_deg),
                        e.row.lon_deg + east / metres_per_degree_lon(e.row.lat_deg), e.row.altitude_m});
    return ring;
}

std::vector<GeoFeature> dispersion_features(const model::TrajectoryTable& t, const model::DispersionResult& r) {
    std::vector<GeoFeature> f;
    GeoFeature track{GeoFeature::Kind::line, "predicted ascent", {}, {}};
    for (std::size_t i = 0; i < t.size(); ++i) track.points.push_back({t.lat_deg[i], t.lon_deg[i], t.altitude_m[i]});
    f.push_back(track);
    for (const auto& e : r.ellipses) {
        GeoFeature poly{GeoFeature::Kind::polygon, fmt::format("{} ellipse at {:.0f} m (P = {:.4g})", r.ellipse_kind, e.row.altitude_m, r.probability),
                        ellipse_ring(e, e.ellipse), {}};
        poly.properties = {{"altitude_m", e.row.altitude_m}, {"probability", r.probability}, {"k", r.k},
                           {"ellipse_kind", r.ellipse_kind}, {"sigma_east_m", e.row.sigma_east_m()},
                           {"sigma_north_m", e.row.sigma_north_m()}, {"cov_east_north_m2", e.row.terms.cov_east_north_m2()},
                           {"semi_major_m", e.ellipse.semi_major_m}, {"semi_minor_m", e.ellipse.semi_minor_m},
                           {"azimuth_deg", e.ellipse.azimuth_deg}};
        f.push_back(poly);
        GeoFeature centre{GeoFeature::Kind::point, fmt::format("predicted position at {:.0f} m", e.row.altitude_m),
                          {{e.row.lat_deg, e.row.lon_deg, e.row.altitude_m}}, {}};
        centre.properties = {{"altitude_m", e.row.altitude_m}, {"time_s", e.row.time_s}};
        f.push_back(centre);
    }
    return f;
}

void draw_sigma_figure(const model::DispersionResult& r, const std::filesystem::path& out) {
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
                                     east ? t.east_p : t.north_p, east ? t.east_t : t.north_t, east ? t.east_m : t.north_m};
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
    draw({panel(true), panel(false)}, Layout{1, 2, "position error of the ascent, " + r.method, 1200, 600}, out);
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
    for (std::size_t k = 0; k < r.ellipses.size(); ++k) {
        const auto& el = r.ellipses[k];
        const auto [ce, cn] = east_north_m(lat0, lon0, el.row.lat_deg, el.row.lon_deg);
        const bool first = k == 0;
        f.extra_commands.push_back(fmt::format("set label '{:.0f} km' at {:.3f},{:.3f} center front", el.row.altitude_m / 1000.0,
                                               ce / 1000.0, (cn - el.covariance.semi_major_m * 1.08) / 1000.0));
        if (k < points.size() && !points[k].empty()) {
            Series p{first ? "Monte Carlo positions" : "", {}, {}, "points", "pt 7 ps 0.4 lc rgb '#888888'"};
            for (const auto& [e, n] : points[k]) p.x.push_back(e / 1000.0), p.y.push_back(n / 1000.0);
            f.series.push_back(p);
        }
        const std::pair<const model::Ellipse*, const char*> shapes[3] = {
            {&el.covariance, "lw 2 lc rgb '#d62728'"}, {&el.paper, "lw 2 dt 2 lc rgb '#1f77b4'"}, {&el.wind_only, "lw 1 dt 3 lc rgb '#2ca02c'"}};
        const char* names[3] = {"covariance ellipse", "paper ellipse", "wind-only ellipse"};
        for (int s = 0; s < 3; ++s) {
            Series ring{first ? names[s] : "", {}, {}, "lines", shapes[s].second};
            auto outline = model::ellipse_outline(*shapes[s].first, 90);
            outline.push_back(outline.front());
            for (const auto& [e, n] : outline) ring.x.push_back((ce + e) / 1000.0), ring.y.push_back((cn + n) / 1000.0);
            f.series.push_back(ring);
        }
    }
    // Equal axes: give the canvas the data's aspect so that the map fills it.
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& ser : f.series)
        for (std::size_t i = 0; i < ser.x.size(); ++i)
            x0 = std::min(x0, ser.x[i]), x1 = std::max(x1, ser.x[i]), y0 = std::min(y0, ser.y[i]), y1 = std::max(y1, ser.y[i]);
    if (x1 > x0 && y1 > y0) f.height_px = static_cast<int>(std::clamp(260.0 + 820.0 * (y1 - y0) / (x1 - x0), 480.0, 1100.0));
    draw(f, out);
}

}  // namespace bdisp::report

#include "model/monte_carlo.hpp"

namespace bdisp::report {

std::string monte_carlo_points_csv(const model::MonteCarloResult& mc, const std::vector<double>& altitudes_m) {
    std::string s = "run,altitude_m,lat_deg,lon_deg,east_m,north_m,gas_mass_error_kg,reached,stop_altitude_m\n";
    for (std::size_t i = 0; i < mc.runs.size(); ++i)
        for (std::size_t k = 0; k < altitudes_m.size(); ++k) {
            const auto& p = mc.runs[i].lat_lon_deg[k];
            if (!p) continue;
            const auto [lat0, lon0] = mc.nominal_lat_lon_deg[k];
            const double east = std::remainder(p->second - lon0, 360.0) * metres_per_degree_lon(lat0, altitudes_m[k]);
            const double north = (p->first - lat0) * metres_per_degree_lat(lat0, altitudes_m[k]);
            const bool reached = k < mc.runs[i].reached.size() && mc.runs[i].reached[k];
            const double stop = k < mc.runs[i].stop_altitude_m.size() ? mc.runs[i].stop_altitude_m[k] : altitudes_m[k];
            s += fmt::format("{},{:.1f},{:.7f},{:.7f},{:.2f},{:.2f},{:.4f},{},{:.1f}\n", i, altitudes_m[k], p->first, p->second,
                             east, north, mc.runs[i].gas_mass_error_kg, reached ? 1 : 0, stop);
        }
    return s;
}

void draw_monte_carlo(const model::MonteCarloResult& mc, const model::DispersionResult& nominal,
                      const std::filesystem::path& out) {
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
            pts.x.push_back(std::remainder(run.lat_lon_deg[k]->second - lon0, 360.0) * metres_per_degree_lon(lat0, row.altitude_m) / 1000.0);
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
        panels.push_back(f);
    }
    const int n = static_cast<int>(panels.size());
    draw(panels, Layout{1, n, fmt::format("Monte Carlo check of the analytic dispersion ({} runs, P = {:.4g})", mc.runs.size(), nominal.probability),
                        std::min(600 * n, 1800), 640},
         out);
}

}  // namespace bdisp::report
