#include "model/forecast_profiles.hpp"
#include "model/profile_extension.hpp"

#include "core/constants.hpp"
#include "core/error.hpp"
#include "ingest/grib_decoder.hpp"
#include "ingest/grib_file.hpp"
#include "ingest/message_info.hpp"
#include "ingest/profile_assembler.hpp"
#include "ingest/site_interpolator.hpp"

#include <fmt/core.h>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>

namespace bdisp::model {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> expand(const std::vector<fs::path>& paths) {
    std::vector<fs::path> files;
    for (const auto& p : paths) {
        std::error_code ec;
        if (fs::is_directory(p, ec)) {
            std::vector<fs::path> in_dir;
            for (const auto& e : fs::recursive_directory_iterator(p))
                if (e.is_regular_file()) in_dir.push_back(e.path());
            std::sort(in_dir.begin(), in_dir.end());
            files.insert(files.end(), in_dir.begin(), in_dir.end());
        } else if (fs::exists(p, ec)) {
            files.push_back(p);
        } else {
            throw DataError(fmt::format("the forecast path '{}' does not exist", p.string()));
        }
    }
    if (files.empty()) throw DataError("the forecast paths hold no files");
    return files;
}

using ValuesByKey = std::map<ingest::ProfileKey, std::vector<ingest::FieldValue>>;

std::string list_runs(const std::set<UtcSeconds>& runs) {
    std::string s;
    for (auto r : runs) s += (s.empty() ? "" : ", ") + format_iso8601(r);
    return s;
}

// The run to use: `base_time` when given, else the latest issued at or before the launch.
UtcSeconds select_run(const std::set<UtcSeconds>& runs, UtcSeconds launch_time, std::optional<UtcSeconds> base_time) {
    if (base_time) {
        if (!runs.count(*base_time))
            throw DataError(fmt::format("the forecast run {} asked by --base is not in the files (runs: {})",
                                        format_iso8601(*base_time), list_runs(runs)));
        return *base_time;
    }
    auto it = runs.upper_bound(launch_time);
    if (it == runs.begin())
        throw DataError(fmt::format("every forecast run in the files was issued after the launch at {} (runs: {})",
                                    format_iso8601(launch_time), list_runs(runs)));
    return *std::prev(it);
}

// The complete profiles of every step of run `base` (sorted by valid time), extended down to the
// launch altitude; `missing` collects what incomplete steps lack.
std::vector<ingest::SiteProfile> assemble_run(const ValuesByKey& by_key, UtcSeconds base, double launch_altitude_m,
                                              std::vector<std::string>& missing) {
    std::vector<ingest::SiteProfile> out;
    for (const auto& [key, values] : by_key) {
        if (key.base_time != base) continue;
        const ingest::AssemblyResult a = ingest::assemble_profile(key, values);
        if (!a.complete()) {
            missing.push_back(fmt::format("step {} h: {}", key.step_h, a.missing_text()));
            continue;
        }
        ingest::SiteProfile p = *a.profile;
        extend_profile_down(p, launch_altitude_m);
        out.push_back(std::move(p));
    }
    std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.key.valid_time() < b.key.valid_time(); });
    return out;
}

void check_covers_launch(const std::vector<ingest::SiteProfile>& profiles, UtcSeconds base, UtcSeconds launch_time,
                         double time_margin_s) {
    const UtcSeconds first = profiles.front().key.valid_time();
    const UtcSeconds last = profiles.back().key.valid_time();
    const double lt = static_cast<double>(launch_time);
    if (lt < static_cast<double>(first) - time_margin_s || lt > static_cast<double>(last) + time_margin_s)
        throw DataError(fmt::format(
            "the forecast run {} is valid from {} to {} (steps {}); the launch at {} is not covered (margin {:.0f} h)",
            format_iso8601(base), format_iso8601(first), format_iso8601(last), profiles.size(),
            format_iso8601(launch_time), time_margin_s / 3600.0));
}

std::set<UtcSeconds> runs_of(const ValuesByKey& by_key) {
    std::set<UtcSeconds> runs;
    for (const auto& [key, values] : by_key) runs.insert(key.base_time);
    return runs;
}

std::string no_forecast_message(std::size_t n_files) {
    return fmt::format(
        "the {} forecast file(s) hold no deterministic or control forecast of u, v, t and geopotential", n_files);
}

}  // namespace

ForecastProfiles load_forecast_profiles(const std::vector<fs::path>& paths, double lat_deg, double lon_deg,
                                        UtcSeconds launch_time, double launch_altitude_m,
                                        std::optional<UtcSeconds> base_time, double time_margin_s) {
    const std::vector<fs::path> files = expand(paths);
    const ingest::SiteDecoder decoder(lat_deg, lon_deg);
    ValuesByKey by_key;
    ForecastProfiles out;
    for (const auto& f : files) {
        const ingest::FileDecodeResult r = decoder.decode_file(f);
        ++out.n_files;
        out.n_messages += r.n_messages;
        for (const auto& v : r.values)
            if (v.key.kind == ingest::ProfileKind::forecast && v.key.ensemble_number == 0) by_key[v.key].push_back(v);
    }
    if (by_key.empty()) throw DataError(no_forecast_message(files.size()));
    const std::set<UtcSeconds> runs = runs_of(by_key);
    out.base_time = select_run(runs, launch_time, base_time);
    for (auto r : runs)
        if (r != out.base_time) out.other_runs.push_back(r);
    std::vector<std::string> missing;
    out.profiles = assemble_run(by_key, out.base_time, launch_altitude_m, missing);
    if (out.profiles.empty())
        throw DataError(fmt::format("no step of the forecast run {} has a complete profile ({})",
                                    format_iso8601(out.base_time), fmt::join(missing, "; ")));
    check_covers_launch(out.profiles, out.base_time, launch_time, time_margin_s);
    return out;
}

namespace {

// Weighted sum of a decoded field at one site; nullopt where every stencil point is missing.
std::optional<double> weighted(const std::vector<double>& values, const ingest::SiteWeights& w, bool has_bitmap,
                               double missing) {
    double sum = 0.0, wsum = 0.0;
    for (std::size_t k = 0; k < w.index.size(); ++k) {
        const double v = values[static_cast<std::size_t>(w.index[k])];
        if (has_bitmap && v == missing) continue;
        sum += w.weight[k] * v;
        wsum += w.weight[k];
    }
    if (wsum <= 0.0) return std::nullopt;
    return sum / wsum;
}

}  // namespace

ForecastLattice load_forecast_lattice(const std::vector<fs::path>& paths, double lat_deg, double lon_deg,
                                      UtcSeconds launch_time, double launch_altitude_m,
                                      std::optional<UtcSeconds> base_time, const ForecastArea& area,
                                      double time_margin_s) {
    if (!(area.half_width_deg > 0.0) || !(area.spacing_deg > 0.0) || area.spacing_deg > area.half_width_deg)
        throw DataError(fmt::format("the forecast area half-width {} deg and spacing {} deg must be positive, the "
                                    "spacing not larger than the half-width",
                                    area.half_width_deg, area.spacing_deg));
    ForecastLattice out;
    const int n_half = static_cast<int>(std::ceil(area.half_width_deg / area.spacing_deg));
    const double coslat = std::max(0.1, std::cos(lat_deg * constants::deg_to_rad));
    std::size_t centre_lat = 0;  // index of the launch latitude (rows beyond a pole are dropped)
    for (int i = -n_half; i <= n_half; ++i) {
        const double la = lat_deg + i * area.spacing_deg;
        if (i == 0) centre_lat = out.lats_deg.size();
        if (la >= -90.0 && la <= 90.0) out.lats_deg.push_back(la);
        out.lons_deg.push_back(lon_deg + i * area.spacing_deg / coslat);
    }
    const std::size_t n_sites = out.lats_deg.size() * out.lons_deg.size();
    std::vector<std::unique_ptr<ingest::SiteWeightCache>> caches;
    for (double la : out.lats_deg)
        for (double lo : out.lons_deg)
            caches.push_back(std::make_unique<ingest::SiteWeightCache>(la, lo, ingest::InterpMethod::bilinear));
    std::vector<bool> outside(n_sites, false);
    std::vector<ValuesByKey> by_site(n_sites);

    const std::vector<fs::path> files = expand(paths);
    ingest::ConceptCache concepts;
    const ingest::SelectOptions select{false};
    std::vector<double> values;
    for (const auto& f : files) {
        ingest::GribFile file(f);
        const std::string path = f.string();
        std::shared_ptr<const std::vector<double>> last_pv;
        ++out.n_files;
        while (auto msg = file.next()) {
            codes_handle* h = msg->get();
            ++out.n_messages;
            ingest::Classification c = ingest::classify_message(h, select, path, msg->index, &concepts);
            if (!c.slot || c.slot->key.kind != ingest::ProfileKind::forecast || c.slot->key.ensemble_number != 0)
                continue;
            std::size_t n = 0;
            ingest::check(codes_get_size(h, "values", &n), "cannot read the number of values", path, msg->index,
                          "values");
            values.resize(n);
            ingest::check(codes_get_double_array(h, "values", values.data(), &n), "cannot decode the values", path,
                          msg->index, "values");
            long bitmap = 0;
            double missing = 0.0;
            const bool has_bitmap = codes_get_long(h, "bitmapPresent", &bitmap) == CODES_SUCCESS && bitmap != 0;
            if (has_bitmap)
                ingest::check(codes_get_double(h, "missingValue", &missing), "cannot read key", path, msg->index,
                              "missingValue");
            std::shared_ptr<const std::vector<double>> pv;
            if (c.slot->level_type == ingest::LevelType::hybrid) {
                std::size_t n_pv = 0;
                if (codes_get_size(h, "pv", &n_pv) == CODES_SUCCESS && n_pv > 0) {
                    std::vector<double> v(n_pv);
                    ingest::check(codes_get_double_array(h, "pv", v.data(), &n_pv), "cannot read the PV array", path,
                                  msg->index, "pv");
                    if (!last_pv || *last_pv != v) last_pv = std::make_shared<const std::vector<double>>(std::move(v));
                    pv = last_pv;
                }
            }
            for (std::size_t s = 0; s < n_sites; ++s) {
                if (outside[s]) continue;
                std::shared_ptr<const ingest::SiteWeights> w;
                try {
                    w = caches[s]->weights(h, msg->grid_key, path, msg->index);
                } catch (const DataError&) {
                    outside[s] = true;  // this lattice point is not covered by the grid
                    continue;
                }
                const std::optional<double> v = weighted(values, *w, has_bitmap, missing);
                if (!v) continue;
                ingest::FieldValue fv;
                fv.key = c.slot->key;
                fv.level_type = c.slot->level_type;
                fv.level = c.slot->level;
                fv.variable = c.slot->variable;
                fv.value = *v;
                fv.message_index = msg->index;
                fv.file = path;
                fv.pv = pv;
                by_site[s][fv.key].push_back(std::move(fv));
            }
        }
    }
    const std::size_t centre = centre_lat * out.lons_deg.size() + static_cast<std::size_t>(n_half);
    if (outside[centre])
        throw DataError(fmt::format("the forecast grids do not cover the launch site {:.4f}N {:.4f}E", lat_deg, lon_deg));
    // The run: chosen on the launch site's neighbourhood (every site sees the same messages).
    std::set<UtcSeconds> runs;
    for (std::size_t s = 0; s < n_sites; ++s)
        if (!outside[s])
            for (auto r : runs_of(by_site[s])) runs.insert(r);
    if (runs.empty()) throw DataError(no_forecast_message(files.size()));
    out.base_time = select_run(runs, launch_time, base_time);
    for (auto r : runs)
        if (r != out.base_time) out.other_runs.push_back(r);
    out.sites.resize(n_sites);
    std::vector<std::string> missing;
    for (std::size_t s = 0; s < n_sites; ++s) {
        if (!outside[s]) out.sites[s] = assemble_run(by_site[s], out.base_time, launch_altitude_m, missing);
        if (out.sites[s].empty()) ++out.n_sites_missing;
    }
    if (out.sites[centre].empty())
        throw DataError(fmt::format("no step of the forecast run {} has a complete profile at the launch site{}",
                                    format_iso8601(out.base_time),
                                    missing.empty() ? std::string{} : " (" + missing.front() + ")"));
    check_covers_launch(out.sites[centre], out.base_time, launch_time, time_margin_s);
    return out;
}

AreaAtmosphereField::AreaAtmosphereField(ForecastLattice lattice) : m_lattice(std::move(lattice)) {
    const auto& l = m_lattice;
    if (l.lats_deg.size() < 2 || l.lons_deg.size() < 2 || l.sites.size() != l.lats_deg.size() * l.lons_deg.size())
        throw DataError("the forecast lattice needs at least 2 x 2 points");
    for (const auto& site : l.sites)
        m_fields.push_back(site.empty() ? nullptr : std::make_unique<ProfileAtmosphereField>(site));
}

AtmosphereSample AreaAtmosphereField::at(double lat_deg, double lon_deg, double altitude_m, double time_s) const {
    const auto& la = m_lattice.lats_deg;
    const auto& lo = m_lattice.lons_deg;
    auto leaves = [&] {
        return DataError(fmt::format("the trajectory leaves the forecast area at {:.4f}N {:.4f}E (decoded area "
                                     "{:.2f}..{:.2f}N, {:.2f}..{:.2f}E)",
                                     lat_deg, lon_deg, la.front(), la.back(), lo.front(), lo.back()));
    };
    if (!(lat_deg >= la.front() && lat_deg <= la.back() && lon_deg >= lo.front() && lon_deg <= lo.back()))
        throw leaves();
    const std::size_t i = std::min<std::size_t>(
        static_cast<std::size_t>(std::upper_bound(la.begin(), la.end(), lat_deg) - la.begin()), la.size() - 1);
    const std::size_t j = std::min<std::size_t>(
        static_cast<std::size_t>(std::upper_bound(lo.begin(), lo.end(), lon_deg) - lo.begin()), lo.size() - 1);
    const double wy = (lat_deg - la[i - 1]) / (la[i] - la[i - 1]);
    const double wx = (lon_deg - lo[j - 1]) / (lo[j] - lo[j - 1]);
    const std::size_t n_lon = lo.size();
    const std::array<std::size_t, 4> corner{(i - 1) * n_lon + (j - 1), (i - 1) * n_lon + j, i * n_lon + (j - 1),
                                            i * n_lon + j};
    const std::array<double, 4> weight{(1 - wy) * (1 - wx), (1 - wy) * wx, wy * (1 - wx), wy * wx};
    AtmosphereSample s;
    double ln_p = 0.0;
    for (std::size_t k = 0; k < 4; ++k) {
        const auto& f = m_fields[corner[k]];
        if (!f) throw leaves();
        const AtmosphereSample c = f->at(lat_deg, lon_deg, altitude_m, time_s);
        s.u_m_s += weight[k] * c.u_m_s;
        s.v_m_s += weight[k] * c.v_m_s;
        s.temperature_k += weight[k] * c.temperature_k;
        ln_p += weight[k] * std::log(c.pressure_pa);
    }
    s.pressure_pa = std::exp(ln_p);
    s.density_kg_m3 = s.pressure_pa / (constants::r_air_j_kg_k * s.temperature_k);
    return s;
}

}  // namespace bdisp::model
