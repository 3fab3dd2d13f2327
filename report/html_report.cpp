#include "report/html_report.hpp"

#include "report/geo_output.hpp"

#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "model/ellipse.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string_view>

namespace bdisp::report {

namespace detail {
/// Leaflet's files, embedded at build time (report/web/embed_assets.cmake); empty when unknown.
std::string_view web_asset(std::string_view name);
}  // namespace detail

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// ---- CSV by column name ------------------------------------------------------------------------

/// The named columns of a CSV file as numbers, one vector per name.
std::vector<std::vector<double>> read_columns(const fs::path& path, const std::vector<std::string>& names) {
    std::ifstream in(path);
    if (!in) throw DataError(fmt::format("cannot open {}", path.string()));
    std::string line;
    if (!std::getline(in, line)) throw DataError(fmt::format("{} is empty: no header row", path.string()));
    const auto header = model::split_csv_line(line);
    std::vector<std::size_t> col;
    for (const auto& n : names) {
        const auto it = std::find(header.begin(), header.end(), n);
        if (it == header.end()) throw DataError(fmt::format("{} has no column {}", path.string(), n));
        col.push_back(static_cast<std::size_t>(it - header.begin()));
    }
    std::vector<std::vector<double>> out(names.size());
    long row = 1;
    while (std::getline(in, line)) {
        ++row;
        if (line.empty() || line == "\r") continue;
        const auto cells = model::split_csv_line(line);
        for (std::size_t k = 0; k < names.size(); ++k) {
            const std::string cell = col[k] < cells.size() ? cells[col[k]] : "";
            double v = 0;
            const auto [p, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
            if (ec != std::errc() || p != cell.data() + cell.size() || !std::isfinite(v))
                throw DataError(
                    fmt::format("{}: row {}, column {}: '{}' is not a number", path.string(), row, names[k], cell));
            out[k].push_back(v);
        }
    }
    return out;
}

// ---- HTML pieces -------------------------------------------------------------------------------

std::string base64(std::string_view bytes) {
    static constexpr char table[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((bytes.size() + 2) / 3 * 4);
    std::size_t i = 0;
    for (; i + 2 < bytes.size(); i += 3) {
        const unsigned v = static_cast<unsigned char>(bytes[i]) << 16 | static_cast<unsigned char>(bytes[i + 1]) << 8 |
                           static_cast<unsigned char>(bytes[i + 2]);
        out += table[v >> 18 & 63], out += table[v >> 12 & 63], out += table[v >> 6 & 63], out += table[v & 63];
    }
    if (i < bytes.size()) {
        unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
        if (i + 1 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
        out += table[v >> 18 & 63], out += table[v >> 12 & 63];
        out += i + 1 < bytes.size() ? table[v >> 6 & 63] : '=';
        out += '=';
    }
    return out;
}

std::string asset(std::string_view name) {
    const auto a = detail::web_asset(name);
    if (a.empty()) throw Error(fmt::format("the build embedded no {} (Leaflet from npm)", name));
    return std::string(a);
}

/// leaflet.css with its images as data: URIs (the page loads nothing from disk).
std::string leaflet_css() {
    std::string css = asset("leaflet.css");
    for (const char* img :
         {"layers.png", "layers-2x.png", "marker-icon.png", "marker-icon-2x.png", "marker-shadow.png"}) {
        const std::string from = fmt::format("url(images/{})", img);
        const std::string to =
            fmt::format("url(data:image/png;base64,{})", base64(asset(fmt::format("images/{}", img))));
        for (std::size_t p = css.find(from); p != std::string::npos; p = css.find(from, p + to.size()))
            css.replace(p, from.size(), to);
    }
    return css;
}

/// leaflet.js without its source-map comment, safe inside <script>.
std::string leaflet_js() {
    std::string js = asset("leaflet.js");
    if (const auto p = js.rfind("//# sourceMappingURL"); p != std::string::npos) js.erase(p);
    return js;
}

/// JSON for a <script> block: "</" cannot close it.
std::string script_json(const json& j) {
    std::string s = j.dump();
    for (std::size_t p = s.find("</"); p != std::string::npos; p = s.find("</", p + 3)) s.replace(p, 2, "<\\/");
    return s;
}

double round_to(double v, double step) { return std::round(v / step) * step; }

json lat_lon(double lat, double lon) { return json::array({round_to(lat, 1e-5), round_to(lon, 1e-5)}); }

double get_or(const json& j, const char* key, double fallback) {
    return j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

/// A "nice" tick step for a range: 1, 2 or 5 times a power of ten, about n ticks.
double tick_step(double range, int n) {
    const double raw = range / n;
    const double p = std::pow(10.0, std::floor(std::log10(raw)));
    for (double m : {1.0, 2.0, 5.0, 10.0})
        if (raw <= m * p) return m * p;
    return 10.0 * p;
}

/// sigma_E(h) and sigma_N(h) as an inline SVG line chart (km against km). The tick labels carry
/// class="x-tick" / "y-tick" and the lines data-series="sigma_east" / "sigma_north" (for tests).
std::string sigma_svg(const std::vector<SigmaRow>& rows) {
    const double w = 640, h = 440, left = 60, right = 20, top = 20, bottom = 50;
    double x_max = 0, y_max = 0;
    for (const auto& r : rows)
        x_max = std::max({x_max, r.sigma_east_m, r.sigma_north_m}), y_max = std::max(y_max, r.altitude_m);
    x_max = std::max(x_max / 1000.0, 1e-3) * 1.05;
    y_max = std::max(y_max / 1000.0, 1e-3);
    const double dx = tick_step(x_max, 6), dy = tick_step(y_max, 6);
    x_max = std::ceil(x_max / dx) * dx;
    y_max = std::ceil(y_max / dy) * dy;
    auto X = [&](double km) { return left + (w - left - right) * km / x_max; };
    auto Y = [&](double km) { return h - bottom - (h - top - bottom) * km / y_max; };
    std::string s = fmt::format(
        R"s(<svg class="chart" xmlns="http://www.w3.org/2000/svg" width="{}" height="{}" viewBox="0 0 {} {}">)s", w, h,
        w, h);
    s += fmt::format(R"s(<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#333"/>)s", left, top,
                     w - left - right, h - top - bottom);
    for (double v = 0; v <= x_max + 1e-9; v += dx)
        s += fmt::format(
            R"s(<line x1="{0:.1f}" y1="{1}" x2="{0:.1f}" y2="{2}" stroke="#ddd"/><text class="x-tick" x="{0:.1f}" y="{3}" text-anchor="middle">{4:g}</text>)s",
            X(v), top, h - bottom, h - bottom + 16, round_to(v, dx / 100));
    for (double v = 0; v <= y_max + 1e-9; v += dy)
        s += fmt::format(
            R"s(<line x1="{1}" y1="{0:.1f}" x2="{2}" y2="{0:.1f}" stroke="#ddd"/><text class="y-tick" x="{3}" y="{0:.1f}" text-anchor="end" dy="4">{4:g}</text>)s",
            Y(v), left, w - right, left - 6, round_to(v, dy / 100));
    s += fmt::format(R"s(<text x="{}" y="{}" text-anchor="middle">standard deviation of the position (km)</text>)s",
                     (left + w - right) / 2, h - 12);
    s += fmt::format(R"s(<text transform="translate(16 {}) rotate(-90)" text-anchor="middle">altitude (km)</text>)s",
                     (top + h - bottom) / 2);
    const std::pair<const char*, const char*> lines[2] = {{"#1f77b4", "sigma_east"}, {"#ff7f0e", "sigma_north"}};
    for (int k = 0; k < 2; ++k) {
        std::string pts;
        for (const auto& r : rows)
            pts += fmt::format("{:.1f},{:.1f} ", X((k == 0 ? r.sigma_east_m : r.sigma_north_m) / 1000.0),
                               Y(r.altitude_m / 1000.0));
        s += fmt::format(R"s(<polyline data-series="{}" fill="none" stroke="{}" stroke-width="2" points="{}"/>)s",
                         lines[k].second, lines[k].first, pts);
        s += fmt::format(
            R"s(<line x1="{0}" y1="{1}" x2="{2}" y2="{1}" stroke="{3}" stroke-width="2"/><text x="{4}" y="{1}" dy="4">&#963;<tspan baseline-shift="sub">{5}</tspan></text>)s",
            left + 14, top + 18 + 18 * k, left + 40, lines[k].first, left + 46, k == 0 ? "E" : "N");
    }
    return s + "</svg>";
}

std::string fmt_interval(const json& m, const char* lo, const char* hi, double scale, const char* f) {
    if (!m.contains(lo) || !m.contains(hi) || m[lo].is_null() || m[hi].is_null()) return "&ndash;";
    return fmt::format(fmt::runtime(std::string(f) + " &ndash; " + f), m[lo].get<double>() * scale,
                       m[hi].get<double>() * scale);
}

const char* r0_unit(const std::string& var) {
    return var == "u" || var == "v" ? "m&sup2;/s&sup2;" : var == "t" ? "K&sup2;" : "Pa&sup2;";
}

std::string models_table(const json& summary) {
    std::string s =
        "<table><tr><th>variable</th><th>R<sub>0</sub></th><th>95% interval</th><th>Z (km)</th><th>95% "
        "interval</th><th>pairs</th></tr>";
    const json* used = nullptr;
    if (summary.contains("source") && summary["source"].contains("models") && summary["source"]["models"].is_array())
        used = &summary["source"]["models"];
    if (used) {
        for (const auto& m : *used) {
            const std::string var = m.value("variable", "?");
            s += fmt::format("<tr><td>{}</td><td>{:.4g} {}</td><td>{}</td><td>{:.3g}</td><td>{}</td><td>{}</td></tr>",
                             markup_escape(var), get_or(m, "r0", NAN), r0_unit(var),
                             fmt_interval(m, "r0_ci_lo", "r0_ci_hi", 1.0, "{:.4g}"), get_or(m, "z_m", NAN) / 1000.0,
                             fmt_interval(m, "z_ci_lo_m", "z_ci_hi_m", 1e-3, "{:.3g}"),
                             m.contains("n_pairs") ? std::to_string(m["n_pairs"].get<long>()) : "&ndash;");
        }
    } else if (summary.contains("models")) {
        for (const char* var : {"u", "v", "t", "p"}) {
            if (!summary["models"].contains(var)) continue;
            const auto& m = summary["models"][var];
            s += fmt::format(
                "<tr><td>{}</td><td>{:.4g} {}</td><td>&ndash;</td><td>{:.3g}</td><td>&ndash;</td><td>&ndash;</td></tr>",
                var, get_or(m, "r0", NAN), r0_unit(var), get_or(m, "z_m", NAN) / 1000.0);
        }
    }
    s += "</table>";
    if (summary.contains("models"))
        s += fmt::format(
            "<p>gas-mass error &sigma; {:.3g} kg; u&ndash;v error correlation {:.2g}. Source: {}.</p>",
            get_or(summary["models"], "sigma_gas_mass_kg", NAN), get_or(summary["models"], "uv_correlation", 0.0),
            summary.contains("source")
                ? markup_escape(summary["source"].value("source", "?") == "catalog"
                                    ? fmt::format("catalog {}, site {}", summary["source"].value("db", "?"),
                                                  summary["source"].value("site", "?"))
                                    : summary["source"].value("models_file", "a models file"))
                : "?");
    return s;
}

std::string ellipse_table(const json& summary) {
    std::string s = fmt::format(
        "<table><tr><th>altitude (km)</th><th>&sigma;<sub>E</sub> (km)</th><th>&sigma;<sub>N</sub> "
        "(km)</th><th>correlation</th>"
        "<th>{} ellipse (km)</th><th>azimuth (&deg;)</th><th>position</th></tr>",
        markup_escape(summary.value("ellipse_kind", "covariance")));
    for (const auto& r : summary["rows"]) {
        const auto& e = r["ellipse"];
        s += fmt::format(
            "<tr><td>{:.1f}</td><td>{:.2f}</td><td>{:.2f}</td><td>{:+.2f}</td><td>{:.1f} &times; "
            "{:.1f}</td><td>{:.0f}</td>"
            "<td>{:.4f}&deg; N {:.4f}&deg; E</td></tr>",
            get_or(r, "altitude_m", NAN) / 1000.0, get_or(r, "sigma_east_m", NAN) / 1000.0,
            get_or(r, "sigma_north_m", NAN) / 1000.0, get_or(r, "correlation", NAN),
            2 * get_or(e, "semi_major_m", NAN) / 1000.0, 2 * get_or(e, "semi_minor_m", NAN) / 1000.0,
            get_or(e, "azimuth_deg", NAN), get_or(r, "lat_deg", NAN), get_or(r, "lon_deg", NAN));
    }
    return s + "</table>";
}

std::string coverage_table(const json& c) {
    std::string s = fmt::format("<p>{} runs, seed {}, P = {:.4g}; {} failed.</p>", c.value("runs", 0),
                                c.value("seed", 0), get_or(c, "probability", NAN), c.value("failed_runs", 0));
    s += "<table><tr><th>altitude (km)</th><th>runs</th><th>inside covariance ellipse</th><th>inside paper's</th>"
         "<th>inside wind-only</th><th>sample/analytic &sigma;<sub>E</sub></th><th>sample/analytic "
         "&sigma;<sub>N</sub></th></tr>";
    for (const auto& r : c["rows"])
        s += fmt::format(
            "<tr><td>{:.1f}</td><td>{}</td><td>{:.1f}%</td><td>{:.1f}%</td><td>{:.1f}%</td><td>{:.3f}</td><td>{:.3f}</"
            "td></tr>",
            get_or(r, "altitude_m", NAN) / 1000.0, r.value("n_runs", 0), 100 * get_or(r, "inside_frac", NAN),
            100 * get_or(r, "inside_frac_paper", NAN), 100 * get_or(r, "inside_frac_wind_only", NAN),
            get_or(r, "sigma_ratio_east", NAN), get_or(r, "sigma_ratio_north", NAN));
    return s + "</table>";
}

/// A PNG figure under its caption (a heading of the tag given), inlined as a data: URI.
std::string figure_html(const Image& img, const char* heading) {
    return fmt::format("<{0}>{1}</{0}>\n<img class=\"figure\" alt=\"{1}\" src=\"data:image/png;base64,{2}\">\n",
                       heading, markup_escape(img.caption), base64(img.png));
}

/// verify.json as the report shows it: a row per altitude and ellipse kind, the observed coverage at
/// each nominal probability with its exact 95% binomial interval, mean d²/2 with its interval, the
/// PIT histogram's chi² test. The table has id="verification"; every value is verify.json's, rounded.
std::string verification_section(const json& v) {
    std::string s = fmt::format(
        "<p>bdisp verify: site {}, lead {:g} h, {} covariance; {} case(s) verified, {} lacking profiles, {} "
        "failed; training: {}. Coverage: the fraction of the forecast-flown positions whose analysis-flown "
        "truth lies inside the ellipse of nominal probability P (95% exact binomial interval in brackets); "
        "mean d&sup2;/2 is 1 when the covariance is calibrated (docs/verification.md).</p>\n",
        markup_escape(v.value("site", "?")), get_or(v, "lead_h", NAN), markup_escape(v.value("method", "?")),
        v.value("cases", 0L), v.value("cases_missing_profiles", 0L), v.value("cases_failed", 0L),
        v.contains("training") && v["training"].contains("folds")
            ? fmt::format("{} folds of {}", v["training"].value("folds", 0),
                          markup_escape(v["training"].value("blocks", "weeks")))
        : v.contains("training") ? fmt::format("{} to {}", markup_escape(v["training"].value("train_from", "?")),
                                               markup_escape(v["training"].value("train_to", "?")))
                                 : std::string("?"));
    if (get_or(v, "r0_scale", 1.0) != 1.0 || get_or(v, "z_scale", 1.0) != 1.0)
        s += fmt::format(
            "<p>The fitted models were scaled on purpose (R<sub>0</sub> &times; {:g}, Z &times; {:g}): a wrong "
            "catalog.</p>\n",
            get_or(v, "r0_scale", 1.0), get_or(v, "z_scale", 1.0));
    const json alts = v.contains("altitudes") && v["altitudes"].is_array() ? v["altitudes"] : json::array();
    std::vector<double> nominal;
    if (!alts.empty() && alts[0].contains("covariance"))
        for (const auto& c : alts[0]["covariance"]["coverage"]) nominal.push_back(get_or(c, "nominal", NAN));
    s += "<table id=\"verification\"><tr><th>altitude (km)</th><th>ellipse</th><th>cases</th>";
    for (double p : nominal) s += fmt::format("<th>coverage at P = {:g}</th>", p);
    s += "<th>mean d&sup2;/2</th><th>PIT &chi;&sup2; (dof)</th><th>PIT p</th></tr>\n";
    const std::pair<const char*, const char*> kinds[3] = {
        {"covariance", "covariance"}, {"paper", "paper's"}, {"wind_only", "wind-only"}};
    for (const auto& a : alts)
        for (const auto& [key, name] : kinds) {
            if (!a.contains(key)) continue;
            const auto& k = a[key];
            s += fmt::format("<tr><td>{:g}</td><td>{}</td><td>{}</td>", get_or(a, "altitude_m", NAN) / 1000.0, name,
                             k.value("cases", 0L));
            for (const auto& c : k["coverage"]) {
                const json ci = c.contains("interval_95") ? c["interval_95"] : json::array({NAN, NAN});
                s += fmt::format("<td>{:.3f} [{:.3f}&ndash;{:.3f}]</td>", get_or(c, "observed", NAN),
                                 ci[0].is_number() ? ci[0].get<double>() : NAN,
                                 ci[1].is_number() ? ci[1].get<double>() : NAN);
            }
            const json mi =
                k.contains("mean_half_d2_interval_95") ? k["mean_half_d2_interval_95"] : json::array({NAN, NAN});
            s += fmt::format("<td>{:.3f} [{:.3f}&ndash;{:.3f}]</td><td>{:.2f} ({})</td><td>{:.3f}</td></tr>\n",
                             get_or(k, "mean_half_d2", NAN), mi[0].is_number() ? mi[0].get<double>() : NAN,
                             mi[1].is_number() ? mi[1].get<double>() : NAN, get_or(k, "pit_chi2", NAN),
                             k.value("pit_dof", 0), get_or(k, "pit_p_value", NAN));
        }
    return s + "</table>\n";
}

/// The P(target) of montecarlo's coverage.json (its rows with target_* keys), a row per altitude.
/// The table has id="target"; empty when no row carries them.
std::string target_table(const json& coverage) {
    std::string rows;
    for (const auto& r : coverage["rows"]) {
        if (!r.contains("target_probability")) continue;
        const json ci =
            r.contains("target_inside_interval_95") ? r["target_inside_interval_95"] : json::array({NAN, NAN});
        rows += fmt::format(
            "<tr><td>{:g}</td><td>{} of {}</td><td>{:.4f} [{:.4f}&ndash;{:.4f}]</td><td>{:.4f}</td><td>{}</td>"
            "<td>{:.4f}</td></tr>\n",
            get_or(r, "altitude_m", NAN) / 1000.0, r.value("target_n_inside", 0L), r.value("n_runs", 0L),
            get_or(r, "target_inside_frac", NAN), ci[0].is_number() ? ci[0].get<double>() : NAN,
            ci[1].is_number() ? ci[1].get<double>() : NAN, get_or(r, "target_probability", NAN),
            markup_escape(r.value("target_probability_method", "?")), get_or(r, "target_probability_gaussian", NAN));
    }
    if (rows.empty()) return {};
    return "<table id=\"target\"><tr><th>altitude (km)</th><th>Monte Carlo runs inside</th><th>fraction [95% "
           "interval]</th><th>P(target)</th><th>P's method</th><th>single Gaussian's P</th></tr>\n" +
           rows + "</table>\n";
}

/// The ellipse ring of a summary row as (lat, lon) points.
std::vector<std::pair<double, double>> ring_of(const json& row) {
    const auto& e = row["ellipse"];
    const model::Ellipse shape{get_or(e, "semi_major_m", 0.0), get_or(e, "semi_minor_m", 0.0),
                               get_or(e, "azimuth_deg", 0.0), get_or(e, "k", 0.0)};
    const double lat0 = get_or(row, "lat_deg", 0.0), lon0 = get_or(row, "lon_deg", 0.0);
    std::vector<std::pair<double, double>> ring;
    for (const auto& [east, north] : model::ellipse_outline(shape, 90))
        ring.emplace_back(lat0 + north / metres_per_degree_lat(lat0), lon0 + east / metres_per_degree_lon(lat0));
    return ring;
}

const char* page_css = R"css(
body { margin: 0; font: 14px/1.4 sans-serif; color: #222; }
header { padding: 8px 16px; height: 40px; box-sizing: border-box; background: #f4f4f4; border-bottom: 1px solid #ccc; }
header h1 { font-size: 18px; margin: 0; white-space: nowrap; overflow: hidden; text-overflow: ellipsis; }
#map { width: 100%; height: 620px; }
.leaflet-container { background: #d8e8f5; }
main { padding: 8px 16px; max-width: 1300px; }
h2 { font-size: 16px; margin: 20px 0 6px; }
table { border-collapse: collapse; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; }
th { background: #f0f0f0; }
img.figure { max-width: 100%; border: 1px solid #ddd; }
.chart text { font: 12px sans-serif; }
.label { background: rgba(255,255,255,0.85); border: 1px solid #d62728; color: #d62728; font-weight: bold; padding: 0 4px; }
.note { color: #555; }
)css";

const char* page_js = R"js(
(function () {
  const body = document.body;
  const fail = (m) => { body.dataset.bdispErrors = (body.dataset.bdispErrors || '') + m + '; '; };
  window.addEventListener('error', (e) => fail(e.message));
  try {
    const D = BDISP;
    const map = L.map('map', { zoomSnap: 1 });
    map.fitBounds(D.bounds, { padding: [24, 24] });  // a view first: layers are clipped to it
    const coast = L.layerGroup();
    if (D.coast.length) L.polyline(D.coast, { color: '#4d4d4d', weight: 1, interactive: false }).addTo(coast);
    coast.addTo(map);
    const tiles = L.tileLayer('https://tile.openstreetmap.org/{z}/{x}/{y}.png',
      { maxZoom: 18, attribution: '&copy; OpenStreetMap contributors' });
    const mc = L.layerGroup();
    for (const p of D.mc) L.circleMarker(p, { radius: 1.5, stroke: false, fillColor: '#666666', fillOpacity: 0.7 }).addTo(mc);
    mc.addTo(map);
    const ellipses = L.layerGroup();
    for (const e of D.ellipses) {
      L.polygon(e.ring, { color: '#d62728', weight: 2, fillOpacity: 0.06 }).bindPopup(e.popup).addTo(ellipses);
      L.tooltip({ permanent: true, direction: 'right', className: 'label', offset: [6, 0] })
        .setLatLng(e.label_at).setContent(e.label).addTo(ellipses);
    }
    ellipses.addTo(map);
    const track = L.polyline(D.track, { color: '#e6007e', weight: 3, opacity: 1 }).bindPopup('predicted ascent');
    track.addTo(map);
    L.circleMarker(D.launch, { radius: 7, color: '#ffffff', weight: 2, fillColor: '#1a9641', fillOpacity: 1 })
      .bindTooltip('launch').addTo(map);
    const area = L.layerGroup();
    for (const poly of D.target_area)
      L.polygon(poly, { color: '#ff7f00', weight: 2, opacity: 1, fillColor: '#ff7f00', fillOpacity: 0.08 })
        .bindTooltip(D.target_area_label).addTo(area);
    area.addTo(map);
    if (D.predicted) L.circleMarker(D.predicted, { radius: 7, color: '#ffffff', weight: 2, fillColor: '#2c7bb6', fillOpacity: 1 })
      .bindTooltip(D.predicted_label).addTo(map);
    L.control.layers(null, { 'coastlines (GSHHG, offline)': coast, 'OpenStreetMap tiles (online)': tiles,
      'ellipses': ellipses, 'Monte Carlo positions': mc, 'target area': area, 'track': track },
      { collapsed: false }).addTo(map);
    L.control.scale({ imperial: false }).addTo(map);
    // Tiles only when they load: offline the coastlines stay alone, without broken images.
    if (!location.search.includes('offline') && navigator.onLine) {
      const probe = new Image();
      probe.onload = () => { tiles.addTo(map); tiles.bringToBack(); };
      probe.src = 'https://tile.openstreetmap.org/0/0/0.png';
    }
    const r = map.getContainer().getBoundingClientRect();
    const c = map.getCenter();
    body.dataset.bdispView = JSON.stringify({ lat: c.lat, lng: c.lng, zoom: map.getZoom(),
      left: r.left + window.scrollX, top: r.top + window.scrollY, width: r.width, height: r.height });
    body.dataset.bdispStatus = 'ok';
  } catch (e) { fail(String(e)); }
})();
)js";

}  // namespace

std::vector<SigmaRow> read_sigma_csv(const fs::path& path) {
    const auto c = read_columns(path, {"altitude_m", "sigma_east_m", "sigma_north_m"});
    std::vector<SigmaRow> rows;
    for (std::size_t i = 0; i < c[0].size(); ++i) rows.push_back({c[0][i], c[1][i], c[2][i]});
    return rows;
}

std::vector<McPoint> read_points_csv(const fs::path& path) {
    const auto c = read_columns(path, {"altitude_m", "lat_deg", "lon_deg"});
    std::vector<McPoint> pts;
    for (std::size_t i = 0; i < c[0].size(); ++i) pts.push_back({c[0][i], c[1][i], c[2][i]});
    return pts;
}

LonLatBox report_box(const ReportInput& in) {
    LonLatBox b{1e9, -1e9, 1e9, -1e9};
    auto add = [&](double lat, double lon) {
        b.west_deg = std::min(b.west_deg, lon), b.east_deg = std::max(b.east_deg, lon);
        b.south_deg = std::min(b.south_deg, lat), b.north_deg = std::max(b.north_deg, lat);
    };
    for (std::size_t i = 0; i < in.trajectory.size(); ++i) add(in.trajectory.lat_deg[i], in.trajectory.lon_deg[i]);
    if (in.summary.contains("rows"))
        for (const auto& row : in.summary["rows"])
            for (const auto& [lat, lon] : ring_of(row)) add(lat, lon);
    for (const auto& p : in.mc_points) add(p.lat_deg, p.lon_deg);
    if (in.target)
        for (const auto& poly : in.target->polygons)
            for (const auto& q : poly.rings.front()) add(q.lat_deg, q.lon_deg);
    if (b.west_deg > b.east_deg) throw DataError("nothing to map (an empty trajectory)");
    const double margin_lon = std::max(1.0, 0.25 * (b.east_deg - b.west_deg));
    const double margin_lat = std::max(1.0, 0.25 * (b.north_deg - b.south_deg));
    return {b.west_deg - margin_lon, b.east_deg + margin_lon, std::max(-90.0, b.south_deg - margin_lat),
            std::min(90.0, b.north_deg + margin_lat)};
}

std::string html_report(const ReportInput& in) {
    const auto& t = in.trajectory;
    if (t.size() == 0) throw DataError("the trajectory is empty");
    json d;
    d["track"] = json::array();
    for (std::size_t i = 0; i < t.size(); ++i) d["track"].push_back(lat_lon(t.lat_deg[i], t.lon_deg[i]));
    d["launch"] = lat_lon(t.lat_deg.front(), t.lon_deg.front());
    d["ellipses"] = json::array();
    double south = 90, north = -90, west = 1e9, east = -1e9;
    auto extend = [&](double lat, double lon) {
        south = std::min(south, lat), north = std::max(north, lat), west = std::min(west, lon),
        east = std::max(east, lon);
    };
    for (std::size_t i = 0; i < t.size(); ++i) extend(t.lat_deg[i], t.lon_deg[i]);
    const json rows = in.summary.contains("rows") ? in.summary["rows"] : json::array();
    for (const auto& row : rows) {
        json e;
        e["ring"] = json::array();
        std::pair<double, double> east_most{0.0, -1e9};
        for (const auto& [lat, lon] : ring_of(row)) {
            e["ring"].push_back(lat_lon(lat, lon));
            extend(lat, lon);
            if (lon > east_most.second) east_most = {lat, lon};
        }
        const double alt_km = get_or(row, "altitude_m", 0.0) / 1000.0;
        e["label"] = fmt::format("{:g} km", round_to(alt_km, 0.1));
        e["label_at"] = lat_lon(east_most.first, east_most.second);
        e["popup"] = fmt::format(
            "{} ellipse at {:g} km, P = {:.4g}: {:.1f} &times; {:.1f} km at {:.0f}&deg;",
            markup_escape(in.summary.value("ellipse_kind", "covariance")), round_to(alt_km, 0.1),
            get_or(in.summary, "probability", NAN), 2 * get_or(row["ellipse"], "semi_major_m", NAN) / 1000.0,
            2 * get_or(row["ellipse"], "semi_minor_m", NAN) / 1000.0, get_or(row["ellipse"], "azimuth_deg", NAN));
        d["ellipses"].push_back(e);
    }
    if (!rows.empty()) {
        const auto& top = rows.back();
        d["predicted"] = lat_lon(get_or(top, "lat_deg", 0.0), get_or(top, "lon_deg", 0.0));
        d["predicted_label"] =
            fmt::format("predicted point at {:g} km", round_to(get_or(top, "altitude_m", 0.0) / 1000.0, 0.1));
    }
    // The target area: Leaflet's polygon takes [outer, hole, ...] rings of (lat, lon).
    d["target_area"] = json::array();
    const std::string target_tables = in.coverage ? target_table(*in.coverage) : std::string();
    if (in.target) {
        for (const auto& poly : in.target->polygons) {
            json rings = json::array();
            for (const auto& ring : poly.rings) {
                json r = json::array();
                for (const auto& q : ring) {
                    r.push_back(lat_lon(q.lat_deg, q.lon_deg));
                    extend(q.lat_deg, q.lon_deg);
                }
                rings.push_back(r);
            }
            d["target_area"].push_back(rings);
        }
        std::string label = "target area";
        if (in.coverage)
            for (const auto& r : (*in.coverage)["rows"])
                if (r.contains("target_probability"))
                    label +=
                        fmt::format("; at {:g} km P = {:.3f}, {:.1f}% of the Monte Carlo runs",
                                    round_to(get_or(r, "altitude_m", 0.0) / 1000.0, 0.1),
                                    get_or(r, "target_probability", NAN), 100 * get_or(r, "target_inside_frac", NAN));
        d["target_area_label"] = label;
    }
    d["mc"] = json::array();
    for (const auto& p : in.mc_points) {
        d["mc"].push_back(lat_lon(p.lat_deg, p.lon_deg));
        extend(p.lat_deg, p.lon_deg);
    }
    d["bounds"] = json::array({json::array({south, west}), json::array({north, east})});
    d["coast"] = json::array();
    for (const auto& line : in.coastlines) {
        json l = json::array();
        for (const auto& [lon, lat] : line) l.push_back(json::array({round_to(lat, 1e-4), round_to(lon, 1e-4)}));
        d["coast"].push_back(l);
    }

    std::string h;
    h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n";
    h += fmt::format("<title>{}</title>\n", markup_escape(in.title));
    h += fmt::format("<!-- Leaflet {} (BSD-2-Clause, Volodymyr Agafonkin), inlined -->\n<style>\n{}</style>\n",
                     BDISP_LEAFLET_VERSION, leaflet_css());
    h += fmt::format("<style>{}</style>\n<script>\n{}\n</script>\n</head>\n<body>\n", page_css, leaflet_js());
    h += fmt::format("<header><h1>{}</h1></header>\n<div id=\"map\"></div>\n<main>\n", markup_escape(in.title));
    h += fmt::format(
        "<p class=\"note\">Track <span style=\"color:#e6007e\">&#9632;</span> predicted ascent, "
        "<span style=\"color:#1a9641\">&#9679;</span> launch, <span style=\"color:#2c7bb6\">&#9679;</span> "
        "predicted point (the highest asked altitude), "
        "<span style=\"color:#d62728\">&#9711;</span> {} ellipses (P = {:.4g}){}. Coastlines: {}. "
        "Map tiles &copy; OpenStreetMap contributors when online.</p>\n",
        markup_escape(in.summary.value("ellipse_kind", "covariance")), get_or(in.summary, "probability", NAN),
        in.target ? fmt::format(", <span style=\"color:#ff7f00\">&#9634;</span> target area ({})",
                                markup_escape(in.target->source))
                  : std::string(),
        markup_escape(in.coastline_note));
    if (!rows.empty()) h += "<h2>Dispersion at the asked altitudes</h2>\n" + ellipse_table(in.summary) + "\n";
    if (!in.sigma.empty()) h += "<h2>&sigma;(h): position error along the ascent</h2>\n" + sigma_svg(in.sigma) + "\n";
    h += fmt::format("<h2>Error models (lead {:g} h)</h2>\n", get_or(in.summary, "lead_h", NAN)) +
         models_table(in.summary) + "\n";
    if (in.coverage) h += "<h2>Monte Carlo check</h2>\n" + coverage_table(*in.coverage) + "\n";
    if (!target_tables.empty())
        h += fmt::format(
                 "<h2>Target area</h2>\n<p>P(target) at each altitude from montecarlo's coverage.json ({}): "
                 "the analytic distribution integrated over the area, beside the fraction of the runs "
                 "inside it.</p>\n",
                 markup_escape(in.coverage->value("target", "its target area"))) +
             target_tables;
    for (const auto& img : in.images) h += figure_html(img, "h2");
    if (in.verification) {
        h += "<h2>Verification</h2>\n" + verification_section(*in.verification);
        for (const auto& img : in.verification_images) h += figure_html(img, "h3");
    }
    h += "</main>\n<script>\nconst BDISP = " + script_json(d) + ";\n" + page_js + "</script>\n</body></html>\n";
    return h;
}

}  // namespace bdisp::report
