#include "forecast/forecast_profiles.hpp"
#include "model/profile_extension.hpp"

#include "core/constants.hpp"
#include "core/error.hpp"
#include "core/sorted_search.hpp"
#include "core/wire.hpp"
#include "ingest/grib_decoder.hpp"
#include "ingest/grib_file.hpp"
#include "ingest/isolated_decoder.hpp"
#include "ingest/message_info.hpp"
#include "ingest/profile_assembler.hpp"
#include "ingest/site_interpolator.hpp"

#include <fmt/core.h>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <unordered_map>

namespace bdisp::forecast {
namespace {

namespace fs = std::filesystem;

using ValuesByKey = std::map<ProfileKey, std::vector<FieldValue>>;

std::string list_runs(const std::set<UtcSeconds>& runs) {
    std::string s;
    for (auto r : runs) s += (s.empty() ? "" : ", ") + format_iso8601(r);
    return s;
}

// The run to use: `base_time` when given, else the latest issued at or before the launch.
UtcSeconds select_run(const std::set<UtcSeconds>& runs, UtcSeconds launch_time, std::optional<UtcSeconds> base_time) {
    if (base_time) {
        if (!runs.count(*base_time))
            throw DataError(fmt::format("the forecast run {} asked for is not in the files (runs: {})",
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
std::vector<SiteProfile> assemble_run(const ValuesByKey& by_key, UtcSeconds base, double launch_altitude_m,
                                      std::vector<std::string>& missing) {
    std::vector<SiteProfile> out;
    for (const auto& [key, values] : by_key) {
        if (key.base_time != base) continue;
        const ingest::AssemblyResult a = ingest::assemble_profile(key, values);
        if (!a.complete()) {
            missing.push_back(fmt::format("step {} h: {}", key.step_h, a.missing_text()));
            continue;
        }
        SiteProfile p = *a.profile;
        model::extend_profile_down(p, launch_altitude_m);
        out.push_back(std::move(p));
    }
    std::sort(out.begin(), out.end(),
              [](const auto& a, const auto& b) { return a.key.valid_time() < b.key.valid_time(); });
    return out;
}

void check_covers_launch(const std::vector<SiteProfile>& profiles, UtcSeconds base, UtcSeconds launch_time,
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

std::string no_forecast_message(std::size_t n_files, long member) {
    if (member != 0)
        return fmt::format(
            "the {} forecast file(s) hold no forecast of ensemble member {} (GRIB number) of u, v, t "
            "and geopotential",
            n_files, member);
    return fmt::format("the {} forecast file(s) hold no deterministic or control forecast of u, v, t and geopotential",
                       n_files);
}

}  // namespace

std::vector<fs::path> forecast_files(const std::vector<fs::path>& paths, std::vector<std::string>* notes) {
    std::vector<fs::path> files;
    for (const auto& p : paths) {
        std::error_code ec;
        if (fs::is_directory(p, ec)) {
            std::vector<fs::path> others;
            const std::vector<fs::path> in_dir = ingest::grib_files_under(p, &others);
            if (in_dir.empty())
                throw DataError(
                    fmt::format("the forecast folder '{}' holds no GRIB file ({} other file{}; a GRIB file "
                                "has a .grib .grib1 .grib2 or .grb extension, or no extension and GRIB at "
                                "its start)",
                                p.string(), others.size(), others.size() == 1 ? "" : "s"));
            if (!others.empty() && notes) notes->push_back(ingest::not_grib_note(p, others));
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

namespace {

// The reference times of the messages of `files`, read from their bytes (ingest::reference_time_s)
// without ecCodes: all of them and each file's. `usable` is false when a file is not a regular file (a
// pipe or a device is read once, by the decode, in its worker, which a timeout supervises), a message's
// time cannot be read, or a file cannot be walked (the decode names what is wrong): the decode then
// reads every message.
struct ReferenceScan {
    std::vector<fs::path> paths;  // the files scanned
    bool usable = true;
    std::set<UtcSeconds> times;
    /// When usable, per file of `paths`: its fields' reference times and their number. A file none of
    /// whose times the decode may want is not read again (skip_file): it passes every field over.
    struct File {
        std::set<UtcSeconds> times;
        long n_fields = 0;
    };
    std::vector<File> files;
    std::optional<UtcSeconds> latest_at_or_before(UtcSeconds launch) const {
        auto it = times.upper_bound(launch);
        if (it == times.begin()) return std::nullopt;
        return *std::prev(it);
    }
    /// True when the scan read file `i` and every one of its fields fails `may_want` (of its reference time).
    template <class MayWant>
    bool skip_file(std::size_t i, const MayWant& may_want) const {
        return usable && i < files.size() &&
               std::none_of(files[i].times.begin(), files[i].times.end(), [&](UtcSeconds t) { return may_want(t); });
    }
};

ReferenceScan scan_files(const std::vector<fs::path>& files) {
    ReferenceScan scan;
    scan.paths = files;
    try {
        for (const auto& f : files) {
            std::error_code ec;
            if (!fs::is_regular_file(f, ec)) {
                scan.usable = false;
                break;
            }
            ingest::GribFile file(f, true);
            ReferenceScan::File& this_file = scan.files.emplace_back();
            while (file.next([&](const ingest::GribFieldBytes& field) {
                const std::optional<UtcSeconds> t = ingest::reference_time_s(field.bytes);
                if (!t) {
                    scan.usable = false;
                } else {
                    scan.times.insert(*t);
                    this_file.times.insert(*t);
                }
                return false;
            })) {
            }
            this_file.n_fields = file.messages_read();
        }
    } catch (const DataError&) {
        scan.usable = false;
    }
    if (!scan.usable) scan.files.clear();
    return scan;
}

}  // namespace

// The scans of one command, by their list of files (a window decodes its files again from an earlier run,
// or over a wider area).
struct ReferenceScans {
    std::mutex mutex;
    std::vector<std::shared_ptr<const ReferenceScan>> scans;
};

std::shared_ptr<ReferenceScans> make_reference_scans() { return std::make_shared<ReferenceScans>(); }

namespace {

// The scan of `files`: the one of `decoding.scans` with the same files, else a new one (kept there).
std::shared_ptr<const ReferenceScan> scan_reference_times(const std::vector<fs::path>& files,
                                                          const ForecastDecoding& decoding) {
    if (!decoding.scans) return std::make_shared<const ReferenceScan>(scan_files(files));
    ReferenceScans& memo = *decoding.scans;
    {
        const std::lock_guard<std::mutex> lock(memo.mutex);
        for (const auto& s : memo.scans)
            if (s->paths == files) return s;
    }
    auto scan = std::make_shared<const ReferenceScan>(scan_files(files));
    const std::lock_guard<std::mutex> lock(memo.mutex);
    memo.scans.push_back(scan);
    return scan;
}

}  // namespace

ForecastProfiles load_forecast_profiles(const std::vector<fs::path>& paths, double lat_deg, double lon_deg,
                                        UtcSeconds launch_time, double launch_altitude_m,
                                        std::optional<UtcSeconds> base_time, double time_margin_s,
                                        const ForecastDecoding& decoding) {
    const std::vector<fs::path> files = forecast_files(paths);
    const ingest::SiteDecoder decoder(lat_deg, lon_deg);
    std::optional<ingest::IsolatedDecoder> isolated;
    if (decoding.workers) isolated.emplace(lat_deg, lon_deg, ingest::DecodeOptions{}, decoding.workers);
    // Only the messages of the run the launch can use get an ecCodes handle, as in
    // decode_forecast_lattices: with --base that run's reference time; else those from the latest
    // reference time at or before the launch to the launch. When that time is no forecast's (an
    // analysis beside the forecasts) or the asked run is not found, every message is decoded.
    const std::shared_ptr<const ReferenceScan> scan_ptr = scan_reference_times(files, decoding);
    const ReferenceScan& scan = *scan_ptr;
    std::optional<ingest::ReferenceWindow> window;
    if (base_time)
        window = ingest::ReferenceWindow{*base_time, *base_time};
    else if (const auto latest = scan.latest_at_or_before(launch_time); scan.usable && latest)
        window = ingest::ReferenceWindow{*latest, launch_time};
    ValuesByKey by_key;
    ForecastProfiles out;
    const auto decode = [&](const std::optional<ingest::ReferenceWindow>& w) {
        by_key.clear();
        out.n_files = out.n_files_read = out.n_messages = 0;
        for (std::size_t i = 0; i < files.size(); ++i) {
            const fs::path& f = files[i];
            // A file all of whose messages the window passes over is not read again: its fields count as read.
            if (w && scan.skip_file(i, [&](UtcSeconds t) { return t >= w->first_s && t <= w->last_s; })) {
                ++out.n_files;
                out.n_messages += scan.files[i].n_fields;
                if (decoding.on_file) decoding.on_file(out.n_files, static_cast<long>(files.size()));
                continue;
            }
            const ingest::FileDecodeResult r = isolated ? isolated->decode_file(f, w) : decoder.decode_file(f, {}, w);
            ++out.n_files;
            ++out.n_files_read;
            out.n_messages += r.n_messages;
            if (decoding.on_file) decoding.on_file(out.n_files, static_cast<long>(files.size()));
            for (const auto& v : r.values)
                if (v.key.kind == ProfileKind::forecast && v.key.ensemble_number == decoding.member)
                    by_key[v.key].push_back(v);
        }
    };
    decode(window);
    if (window && (by_key.empty() || (base_time && !runs_of(by_key).count(*base_time)))) {
        window.reset();
        decode(window);
    }
    if (by_key.empty()) throw DataError(no_forecast_message(files.size(), decoding.member));
    const std::set<UtcSeconds> runs = runs_of(by_key);
    out.base_time = select_run(runs, launch_time, base_time);
    // With the window, the runs passed over count among the others by their reference times.
    std::set<UtcSeconds> others(runs.begin(), runs.end());
    if (window)
        for (auto t : scan.times)
            if (t < window->first_s || t > window->last_s) others.insert(t);
    others.erase(out.base_time);
    out.other_runs.assign(others.begin(), others.end());
    std::vector<std::string> missing;
    out.profiles = assemble_run(by_key, out.base_time, launch_altitude_m, missing);
    if (out.profiles.empty())
        throw DataError(fmt::format("no step of the forecast run {} has a complete profile ({})",
                                    format_iso8601(out.base_time), fmt::join(missing, "; ")));
    check_covers_launch(out.profiles, out.base_time, launch_time, time_margin_s);
    return out;
}

namespace {

// The lattice points around the launch site, latitude-major (rows beyond a pole dropped);
// `centre` is the index of the launch site.
ForecastLattice make_lattice(double lat_deg, double lon_deg, const ForecastArea& area, std::size_t& centre) {
    if (!(area.half_width_deg > 0.0) || !(area.spacing_deg > 0.0) || area.spacing_deg > area.half_width_deg)
        throw DataError(
            fmt::format("the forecast area half-width {} deg and spacing {} deg must be positive, the "
                        "spacing not larger than the half-width",
                        area.half_width_deg, area.spacing_deg));
    ForecastLattice out;
    const int n_half = static_cast<int>(std::ceil(area.half_width_deg / area.spacing_deg));
    const double coslat = std::max(0.1, std::cos(lat_deg * constants::deg_to_rad));
    std::size_t centre_lat = 0;
    for (int i = -n_half; i <= n_half; ++i) {
        const double la = lat_deg + i * area.spacing_deg;
        if (i == 0) centre_lat = out.lats_deg.size();
        if (la >= -90.0 && la <= 90.0) out.lats_deg.push_back(la);
        out.lons_deg.push_back(lon_deg + i * area.spacing_deg / coslat);
    }
    centre = centre_lat * out.lons_deg.size() + static_cast<std::size_t>(n_half);
    return out;
}

// The stencils of every lattice point on one grid geometry: the union of their grid points
// (read once per message) and each point's weights into that union.
struct GridStencils {
    std::vector<int> points;  // sorted, unique 0-based indexes into the message's values
    struct Term {
        std::uint32_t point;  // into `points`
        double weight;
    };
    std::vector<std::vector<Term>> site_terms;  // empty where the lattice point is outside the grid
    std::vector<bool> outside;
};

GridStencils make_stencils(codes_handle* h, const ForecastLattice& lattice, const std::string& file, long index) {
    GridStencils g;
    const std::size_t n_sites = lattice.lats_deg.size() * lattice.lons_deg.size();
    std::vector<ingest::SiteWeights> w(n_sites);
    g.outside.assign(n_sites, false);
    for (std::size_t s = 0; s < n_sites; ++s) {
        try {
            w[s] = ingest::compute_site_weights(h, lattice.lats_deg[s / lattice.lons_deg.size()],
                                                lattice.lons_deg[s % lattice.lons_deg.size()],
                                                ingest::InterpMethod::bilinear, file, index);
        } catch (const DataError&) {
            g.outside[s] = true;  // this lattice point is not covered by the grid
        }
        g.points.insert(g.points.end(), w[s].index.begin(), w[s].index.end());
    }
    std::sort(g.points.begin(), g.points.end());
    g.points.erase(std::unique(g.points.begin(), g.points.end()), g.points.end());
    g.site_terms.resize(n_sites);
    for (std::size_t s = 0; s < n_sites; ++s)
        for (std::size_t k = 0; k < w[s].index.size(); ++k) {
            const auto at = std::lower_bound(g.points.begin(), g.points.end(), w[s].index[k]) - g.points.begin();
            g.site_terms[s].push_back({static_cast<std::uint32_t>(at), w[s].weight[k]});
        }
    return g;
}

// The field's values at the stencil points: only those points' bits for simple packing without a
// bitmap, else the whole field decoded once. Missing values (bitmap) become NaN.
void read_stencil_values(codes_handle* h, const GridStencils& g, std::vector<double>& out, std::vector<double>& field,
                         const std::string& file, long index) {
    if (ingest::detail::decode_simple_elements(h, g.points, out)) return;
    std::size_t n = 0;
    ingest::check(codes_get_size(h, "values", &n), "cannot read the number of values", file, index, "values");
    field.resize(n);
    ingest::check(codes_get_double_array(h, "values", field.data(), &n), "cannot decode the values", file, index,
                  "values");
    long bitmap = 0;
    double missing = 0.0;
    const bool has_bitmap = codes_get_long(h, "bitmapPresent", &bitmap) == CODES_SUCCESS && bitmap != 0;
    if (has_bitmap)
        ingest::check(codes_get_double(h, "missingValue", &missing), "cannot read key", file, index, "missingValue");
    out.resize(g.points.size());
    for (std::size_t k = 0; k < g.points.size(); ++k) {
        const auto i = static_cast<std::size_t>(g.points[k]);
        if (i >= n)
            throw DataError(
                fmt::format("{}, message {}: interpolation point {} beyond the {} values", file, index, i, n));
        out[k] = has_bitmap && field[i] == missing ? std::numeric_limits<double>::quiet_NaN() : field[i];
    }
}

// One message of a decoded run: where it goes and its value at every lattice point (NaN where
// missing or outside the grid).
struct LatticeMessage {
    ingest::MessageSlot slot;
    long message_index = 0;
    std::size_t file_id = 0;
    std::shared_ptr<const std::vector<double>> pv;
    std::vector<double> site_values;
};

// The weighted sum over the stencil, renormalized over the points that are not missing.
double stencil_sum(const std::vector<GridStencils::Term>& terms, const std::vector<double>& values) {
    double sum = 0.0, wsum = 0.0;
    for (const auto& t : terms) {
        const double v = values[t.point];
        if (std::isnan(v)) continue;
        sum += t.weight * v;
        wsum += t.weight;
    }
    return wsum > 0.0 ? sum / wsum : std::numeric_limits<double>::quiet_NaN();
}

// Which runs a window's decode keeps (decode_forecast_lattices): with a base time only that run;
// else the runs up to the last launch and not before `floor_run`, the latest run issued at or
// before the first launch seen so far (files are read in order, so it only grows).
struct RunFilter {
    std::optional<UtcSeconds> base_time;
    UtcSeconds first_launch = 0, last_launch = 0;
    std::optional<UtcSeconds> floor_run;
    // A message whose reference time (read from its bytes, ingest::reference_time_s) no run the window
    // can use has is passed over without an ecCodes handle: with a base time every other one; else those
    // after the last launch and those before `pass_below` (decode_forecast_lattices checks afterwards
    // that the floor run was not below it).
    bool pass_over = false;
    std::optional<UtcSeconds> pass_below;
    long member = 0;  // the ensemble member decoded (ForecastDecoding::member)
    bool wanted(UtcSeconds run) const {
        if (base_time) return run == *base_time;
        return run <= last_launch && (!floor_run || run >= *floor_run);
    }
    bool may_want(UtcSeconds reference) const {
        if (base_time) return reference == *base_time;
        return reference <= last_launch && (!pass_below || reference >= *pass_below);
    }
};

// What one file gives the lattice.
struct FileLattice {
    std::vector<LatticeMessage> messages;  // of the runs wanted when read, in file order (file_id unset)
    std::vector<UtcSeconds> runs;          // every forecast run of the member decoded in the file
    std::optional<UtcSeconds> floor_run;   // the filter's, after this file
    std::vector<char> outside;             // per lattice point: outside a grid of this file's messages
    long n_messages = 0;
    long n_decoded = 0;                   // the messages classified and read (a handle, or their kind)
    std::vector<UtcSeconds> passed_over;  // the reference times of the messages passed over (RunFilter)
};

// What the decode learnt of the first message of each kind (ingest::message_kind, by its key):
// the keys ecCodes gave it, and its PV array once read (the kind holds section 4 of GRIB2, the GDS
// of GRIB1, where the PV array is: every message of a kind has the same).
struct KnownKind {
    ingest::MessageKeys keys;
    bool pv_read = false;
    std::shared_ptr<const std::vector<double>> pv;
};
using KnownKinds = std::unordered_map<std::string, KnownKind>;

// The values of `g`'s points in message `msg`: its bits for simple packing without a bitmap
// (GribFile::simple_values, equal to ecCodes' decode to the bit), else ecCodes' decode of the field.
void stencil_values(const ingest::GribFile& file, const ingest::GribMessage& msg, const GridStencils& g,
                    std::vector<double>& points, std::vector<double>& field) {
    points.resize(g.points.size());
    if (file.simple_values(msg, g.points.data(), g.points.size(), points.data())) return;
    if (msg.headers_only || !msg.handle)  // no values for ecCodes to decode
        throw DataError(fmt::format("{}, message {}: a stencil point is outside its {} values", file.path(), msg.index,
                                    msg.simple ? msg.simple->n_values : 0));
    read_stencil_values(msg.get(), g, points, field, file.path(), msg.index);
}

// Decodes one file on the lattice `shape`; `grids` keeps the stencils of each grid geometry
// for the next files (weights once per grid), `kinds` what the first message of each kind gave:
// a message of a known kind is classified from its kind's keys and its level (ingest::classify_keys)
// and its values read from its bits, without an ecCodes handle.
FileLattice decode_lattice_file(const fs::path& f, const ForecastLattice& shape, RunFilter filter,
                                std::unordered_map<std::string, GridStencils>& grids, ingest::ConceptCache& concepts,
                                KnownKinds& kinds, const std::function<void(long)>& on_message) {
    using Take = ingest::GribFile::Take;
    const std::size_t n_sites = shape.lats_deg.size() * shape.lons_deg.size();
    FileLattice out;
    out.outside.assign(n_sites, 0);
    const ingest::SelectOptions select{false};
    std::vector<double> points, field;
    std::set<UtcSeconds> runs;
    // Read whole: a lattice needs hundreds of points of each field, more reads than a small field's
    // bytes (GribFile::simple_values then takes them from memory).
    ingest::GribFile file(f);
    const std::string path = f.string();
    std::shared_ptr<const std::vector<double>> last_pv;
    std::set<UtcSeconds> passed_over;
    std::optional<ingest::MessageKind> kind;      // of the field `take` was asked about last
    std::optional<ingest::Classification> known;  // its classification, when its kind is known
    KnownKind* known_kind = nullptr;
    const auto take = [&](const ingest::GribFieldBytes& bytes) {
        kind.reset();
        known.reset();
        known_kind = nullptr;
        if (filter.pass_over) {
            const std::optional<UtcSeconds> reference = ingest::reference_time_s(bytes.bytes);
            if (reference && !filter.may_want(*reference)) {
                passed_over.insert(*reference);
                return Take::skip;
            }
        }
        kind = ingest::message_kind(bytes.bytes);
        if (!kind) return Take::handle;
        const auto k = kinds.find(kind->key);
        if (k == kinds.end()) return Take::handle;
        std::optional<ingest::Classification> c =
            ingest::classify_keys(k->second.keys, kind->level, select, path, file.messages_read() + 1);
        if (!c) return Take::handle;
        if (c->slot) {
            // Its values from its bits: simple packing, a grid whose stencils are known, every point
            // among its values, and its PV array known on model levels.
            const auto g = grids.find(bytes.grid_key);
            if (!bytes.simple || bytes.simple->bits_per_value > 32 || g == grids.end() ||
                (!g->second.points.empty() &&
                 static_cast<std::uint64_t>(g->second.points.back()) >= bytes.simple->n_values) ||
                (c->slot->level_type == LevelType::hybrid && !k->second.pv_read))
                return Take::handle;
        }
        known = std::move(c);
        known_kind = &k->second;
        return Take::bytes;
    };
    if (on_message) on_message(1);
    while (auto msg = file.next_message(take)) {
        codes_handle* h = msg->get();  // null for a message of a known kind
        ++out.n_decoded;
        auto next = [&] {
            if (on_message) on_message(msg->index + 1);
        };
        ingest::Classification c;
        KnownKind* this_kind = known_kind;
        if (h) {
            ingest::MessageKeys keys;
            c = ingest::classify_message(h, select, path, msg->index, &concepts, &keys);
            if (kind)
                this_kind = &kinds.try_emplace(kind->key, KnownKind{std::move(keys), false, nullptr}).first->second;
        } else {
            c = std::move(*known);
        }
        if (!c.slot || c.slot->key.kind != ProfileKind::forecast || c.slot->key.ensemble_number != filter.member) {
            next();
            continue;
        }
        const UtcSeconds run = c.slot->key.base_time;
        if (runs.insert(run).second) out.runs.push_back(run);
        if (!filter.base_time && run <= filter.first_launch && (!filter.floor_run || run > *filter.floor_run))
            filter.floor_run = run;
        if (!filter.wanted(run)) {
            next();
            continue;
        }
        auto g = grids.find(msg->grid_key);
        if (g == grids.end()) g = grids.emplace(msg->grid_key, make_stencils(h, shape, path, msg->index)).first;
        for (std::size_t s = 0; s < n_sites; ++s) out.outside[s] = out.outside[s] || g->second.outside[s];
        stencil_values(file, *msg, g->second, points, field);
        LatticeMessage m;
        m.site_values.resize(n_sites);
        for (std::size_t s = 0; s < n_sites; ++s)
            m.site_values[s] = g->second.outside[s] ? std::numeric_limits<double>::quiet_NaN()
                                                    : stencil_sum(g->second.site_terms[s], points);
        if (c.slot->level_type == LevelType::hybrid) {
            if (h) {
                std::size_t n_pv = 0;
                if (codes_get_size(h, "pv", &n_pv) == CODES_SUCCESS && n_pv > 0) {
                    std::vector<double> v(n_pv);
                    ingest::check(codes_get_double_array(h, "pv", v.data(), &n_pv), "cannot read the PV array", path,
                                  msg->index, "pv");
                    if (!last_pv || *last_pv != v) last_pv = std::make_shared<const std::vector<double>>(std::move(v));
                    m.pv = last_pv;
                }
                if (this_kind) {
                    this_kind->pv_read = true;
                    this_kind->pv = m.pv;
                }
            } else {
                m.pv = this_kind->pv;
            }
        }
        m.slot = std::move(*c.slot);
        m.message_index = msg->index;
        out.messages.push_back(std::move(m));
        next();
    }
    out.floor_run = filter.floor_run;
    out.n_messages = file.messages_read();
    out.passed_over.assign(passed_over.begin(), passed_over.end());
    return out;
}

// The request of decode_lattice_in_worker: the file, the lattice, the filter.
std::string lattice_request(const fs::path& f, const ForecastLattice& shape, const RunFilter& filter) {
    wire::Writer w;
    w.str(f.string());
    w.doubles(shape.lats_deg);
    w.doubles(shape.lons_deg);
    w.u8(filter.base_time ? 1 : 0);
    w.raw<UtcSeconds>(filter.base_time.value_or(0));
    w.raw<UtcSeconds>(filter.first_launch);
    w.raw<UtcSeconds>(filter.last_launch);
    w.u8(filter.floor_run ? 1 : 0);
    w.raw<UtcSeconds>(filter.floor_run.value_or(0));
    w.u8(filter.pass_over ? 1 : 0);
    w.u8(filter.pass_below ? 1 : 0);
    w.raw<UtcSeconds>(filter.pass_below.value_or(0));
    w.raw<long>(filter.member);
    return w.take();
}

std::string put_file_lattice(const FileLattice& r) {
    wire::Writer w;
    w.raw<long>(r.n_messages);
    w.raw<long>(r.n_decoded);
    w.raw<std::uint64_t>(r.runs.size());
    for (auto run : r.runs) w.raw<UtcSeconds>(run);
    w.u8(r.floor_run ? 1 : 0);
    w.raw<UtcSeconds>(r.floor_run.value_or(0));
    w.str(std::string(r.outside.begin(), r.outside.end()));
    w.raw<std::uint64_t>(r.passed_over.size());
    for (auto t : r.passed_over) w.raw<UtcSeconds>(t);
    w.raw<std::uint64_t>(r.messages.size());
    const std::vector<double>* last_pv = nullptr;  // the file's messages share their PV arrays
    for (const auto& m : r.messages) {
        w.raw<int>(static_cast<int>(m.slot.key.kind));
        w.raw(m.slot.key.base_time);
        w.raw(m.slot.key.step_h);
        w.raw(m.slot.key.ensemble_number);
        w.raw<int>(static_cast<int>(m.slot.level_type));
        w.raw(m.slot.level);
        w.str(m.slot.variable);
        w.str(m.slot.grid_type);
        w.raw(m.message_index);
        w.doubles(m.site_values);
        // 0: no PV; 1: the previous message's; 2: a new array follows.
        if (!m.pv) {
            w.u8(0);
        } else if (m.pv.get() == last_pv) {
            w.u8(1);
        } else {
            w.u8(2);
            w.doubles(*m.pv);
            last_pv = m.pv.get();
        }
    }
    return w.take();
}

FileLattice get_file_lattice(const std::string& bytes) {
    wire::Reader in(bytes);
    FileLattice r;
    r.n_messages = in.raw<long>();
    r.n_decoded = in.raw<long>();
    const auto n_runs = in.raw<std::uint64_t>();
    for (std::uint64_t i = 0; i < n_runs; ++i) r.runs.push_back(in.raw<UtcSeconds>());
    const bool has_floor = in.u8() == 1;
    const auto floor = in.raw<UtcSeconds>();
    if (has_floor) r.floor_run = floor;
    const std::string outside = in.str();
    r.outside.assign(outside.begin(), outside.end());
    const auto n_passed = in.raw<std::uint64_t>();
    for (std::uint64_t i = 0; i < n_passed; ++i) r.passed_over.push_back(in.raw<UtcSeconds>());
    const auto n = in.raw<std::uint64_t>();
    std::shared_ptr<const std::vector<double>> pv;
    for (std::uint64_t i = 0; i < n; ++i) {
        LatticeMessage m;
        m.slot.key.kind = static_cast<ProfileKind>(in.raw<int>());
        m.slot.key.base_time = in.raw<decltype(m.slot.key.base_time)>();
        m.slot.key.step_h = in.raw<decltype(m.slot.key.step_h)>();
        m.slot.key.ensemble_number = in.raw<decltype(m.slot.key.ensemble_number)>();
        m.slot.level_type = static_cast<LevelType>(in.raw<int>());
        m.slot.level = in.raw<double>();
        m.slot.variable = in.str();
        m.slot.grid_type = in.str();
        m.message_index = in.raw<long>();
        m.site_values = in.doubles();
        const unsigned pv_kind = in.u8();
        if (pv_kind == 2) pv = std::make_shared<const std::vector<double>>(in.doubles());
        if (pv_kind != 0) m.pv = pv;
        r.messages.push_back(std::move(m));
    }
    return r;
}

FileLattice decode_lattice_in_worker(const ingest::WorkerPool& workers, const fs::path& f, const ForecastLattice& shape,
                                     const RunFilter& filter) {
    return get_file_lattice(workers.call(lattice_decode_request, lattice_request(f, shape, filter), f.string()));
}

}  // namespace

ingest::WorkerHandler lattice_decode_handler() {
    // Kept from request to request: the concepts, and the stencils while the lattice stays the same.
    struct State {
        ingest::ConceptCache concepts;
        KnownKinds kinds;
        std::vector<double> lats_deg, lons_deg;
        std::unordered_map<std::string, GridStencils> grids;
    };
    auto state = std::make_shared<State>();
    return [state](const std::string& payload, const std::function<void(long)>& on_message) {
        wire::Reader in(payload);
        const fs::path f = in.str();
        ForecastLattice shape;
        shape.lats_deg = in.doubles();
        shape.lons_deg = in.doubles();
        RunFilter filter;
        const bool has_base = in.u8() == 1;
        const auto base = in.raw<UtcSeconds>();
        if (has_base) filter.base_time = base;
        filter.first_launch = in.raw<UtcSeconds>();
        filter.last_launch = in.raw<UtcSeconds>();
        const bool has_floor = in.u8() == 1;
        const auto floor = in.raw<UtcSeconds>();
        if (has_floor) filter.floor_run = floor;
        filter.pass_over = in.u8() == 1;
        const bool has_pass_below = in.u8() == 1;
        const auto pass_below = in.raw<UtcSeconds>();
        if (has_pass_below) filter.pass_below = pass_below;
        filter.member = in.raw<long>();
        if (shape.lats_deg != state->lats_deg || shape.lons_deg != state->lons_deg) {
            state->grids.clear();
            state->lats_deg = shape.lats_deg;
            state->lons_deg = shape.lons_deg;
        }
        return put_file_lattice(
            decode_lattice_file(f, shape, filter, state->grids, state->concepts, state->kinds, on_message));
    };
}

struct ForecastLatticeSet::Run {
    ForecastLattice lattice;  // its sites assembled on first use (assemble())
    std::size_t centre = 0;
    std::string missing_at_centre;  // what the launch site's incomplete steps lack
    bool taken = false;
    std::once_flag field_once;
    std::shared_ptr<const AreaAtmosphereField> field;
    // What the assembly reads, released once it is done.
    std::vector<LatticeMessage> messages;
    std::shared_ptr<const std::vector<std::string>> file_names;
    std::shared_ptr<const std::vector<bool>> outside;
    double launch_altitude_m = 0.0;
    std::once_flag assembled;
    void assemble();
};

// The run's profile at every lattice point, from its messages' values there.
void ForecastLatticeSet::Run::assemble() {
    ForecastLattice& l = lattice;
    const UtcSeconds run = l.base_time;
    const std::size_t n_sites = l.lats_deg.size() * l.lons_deg.size();
    l.sites.resize(n_sites);
    // The run's values as the assembler takes them, built once (each with its file and slot) and
    // reused at every lattice point with only the values changed; a point where a message has no
    // value (a bitmap, the edge of a grid) gets a copy without it.
    ValuesByKey all;
    std::vector<FieldValue*> slot_of(messages.size());
    for (const auto& m : messages) {
        FieldValue fv;
        fv.key = m.slot.key;
        fv.level_type = m.slot.level_type;
        fv.level = m.slot.level;
        fv.variable = m.slot.variable;
        fv.message_index = m.message_index;
        fv.file = (*file_names)[m.file_id];
        fv.pv = m.pv;
        all[fv.key].push_back(std::move(fv));
    }
    {
        std::map<ProfileKey, std::size_t> next_of_key;
        for (std::size_t i = 0; i < messages.size(); ++i) {
            const ProfileKey& key = messages[i].slot.key;
            slot_of[i] = &all[key][next_of_key[key]++];
        }
    }
    for (std::size_t s = 0; s < n_sites; ++s) {
        if (!(*outside)[s]) {
            bool complete = true;
            for (std::size_t i = 0; i < messages.size(); ++i) {
                slot_of[i]->value = messages[i].site_values[s];
                complete = complete && !std::isnan(slot_of[i]->value);
            }
            ValuesByKey some;
            if (!complete)
                for (const auto& [key, values] : all)
                    for (const auto& v : values)
                        if (!std::isnan(v.value)) some[key].push_back(v);
            std::vector<std::string> site_missing;
            l.sites[s] = assemble_run(complete ? all : some, run, launch_altitude_m, site_missing);
            if (s == centre && !site_missing.empty()) missing_at_centre = site_missing.front();
        }
        if (l.sites[s].empty()) ++l.n_sites_missing;
    }
    messages.clear();
    messages.shrink_to_fit();
    file_names.reset();
    outside.reset();
}

ForecastLatticeSet decode_forecast_lattices(const std::vector<fs::path>& paths, double lat_deg, double lon_deg,
                                            UtcSeconds first_launch, UtcSeconds last_launch, double launch_altitude_m,
                                            std::optional<UtcSeconds> base_time, const ForecastArea& area,
                                            const ForecastDecoding& decoding) {
    std::size_t centre = 0;
    const ForecastLattice shape = make_lattice(lat_deg, lon_deg, area, centre);
    const std::size_t n_sites = shape.lats_deg.size() * shape.lons_deg.size();
    const std::vector<fs::path> files = forecast_files(paths);
    std::vector<std::string> file_names;
    std::vector<bool> outside;
    std::set<UtcSeconds> seen;                                  // every forecast run in the files
    std::set<UtcSeconds> passed_over;                           // reference times of messages not decoded
    std::map<UtcSeconds, std::vector<LatticeMessage>> decoded;  // the runs the window may use
    std::optional<UtcSeconds> floor_run;                        // latest run at or before first_launch seen so far
    std::unordered_map<std::string, GridStencils> grids;        // by GribMessage::grid_key, across files
    ingest::ConceptCache concepts;
    KnownKinds kinds;  // across files, as the grids
    long n_messages = 0, n_decoded = 0, n_files_read = 0;
    // Only the messages of the runs the window can use get an ecCodes handle (most of the cost of a small
    // message): a first pass reads the reference time of every message from its bytes, and the latest one at
    // or before the first launch bounds the runs from below. Where that time turns out to be no forecast's
    // (an analysis beside the forecasts), or no run or not the asked one is found (the error lists the runs),
    // every message is decoded, as without the pass. A file none of whose messages the window may want is not
    // read again (an archive of one file per run: most of its files).
    const std::shared_ptr<const ReferenceScan> scan_ptr = scan_reference_times(files, decoding);
    const ReferenceScan& scan = *scan_ptr;
    const bool pass_over_first = base_time || scan.usable;
    const std::optional<UtcSeconds> pass_below_first =
        base_time || !scan.usable ? std::nullopt : scan.latest_at_or_before(first_launch);
    const auto decode_files = [&](bool pass_over, std::optional<UtcSeconds> pass_below) {
        file_names.clear();
        outside.assign(n_sites, false);
        seen.clear();
        passed_over.clear();
        decoded.clear();
        floor_run.reset();
        n_messages = n_decoded = n_files_read = 0;
        for (std::size_t i = 0; i < files.size(); ++i) {
            const fs::path& f = files[i];
            const RunFilter filter{base_time, first_launch, last_launch,    floor_run,
                                   pass_over, pass_below,   decoding.member};
            FileLattice r;
            if (pass_over && scan.skip_file(i, [&](UtcSeconds t) { return filter.may_want(t); })) {
                // What decode_lattice_file gives such a file: every field passed over, by its reference time.
                r.n_messages = scan.files[i].n_fields;
                r.passed_over.assign(scan.files[i].times.begin(), scan.files[i].times.end());
                r.outside.assign(n_sites, 0);
                r.floor_run = filter.floor_run;
            } else {
                r = decoding.workers ? decode_lattice_in_worker(*decoding.workers, f, shape, filter)
                                     : decode_lattice_file(f, shape, filter, grids, concepts, kinds, {});
                ++n_files_read;
            }
            file_names.push_back(f.string());
            if (decoding.on_file)
                decoding.on_file(static_cast<long>(file_names.size()), static_cast<long>(files.size()));
            n_messages += r.n_messages;
            n_decoded += r.n_decoded;
            seen.insert(r.runs.begin(), r.runs.end());
            passed_over.insert(r.passed_over.begin(), r.passed_over.end());
            floor_run = r.floor_run;
            // Earlier runs are no longer the latest before any launch of the window.
            if (floor_run) decoded.erase(decoded.begin(), decoded.lower_bound(*floor_run));
            for (std::size_t s = 0; s < n_sites; ++s) outside[s] = outside[s] || r.outside[s] != 0;
            for (auto& m : r.messages) {
                const UtcSeconds run = m.slot.key.base_time;
                if (floor_run && run < *floor_run) continue;
                m.file_id = file_names.size() - 1;
                decoded[run].push_back(std::move(m));
            }
        }
    };
    decode_files(pass_over_first, pass_below_first);
    if (pass_over_first &&
        (seen.empty() ||
         (base_time ? !seen.count(*base_time) : (pass_below_first && (!floor_run || *floor_run < *pass_below_first)))))
        decode_files(false, std::nullopt);
    if (outside[centre])
        throw DataError(
            fmt::format("the forecast grids do not cover the launch site {:.4f}N {:.4f}E", lat_deg, lon_deg));
    if (seen.empty()) throw DataError(no_forecast_message(files.size(), decoding.member));
    if (base_time) select_run(seen, *base_time, base_time);  // throws when the asked run is absent

    ForecastLatticeSet out;
    out.m_base = base_time;
    out.m_all_runs.assign(seen.begin(), seen.end());
    const auto names = std::make_shared<const std::vector<std::string>>(std::move(file_names));
    const auto outside_points = std::make_shared<const std::vector<bool>>(std::move(outside));
    out.m_n_files = files.size();
    for (auto& [run, messages] : decoded) {
        auto r = std::make_shared<ForecastLatticeSet::Run>();
        r->centre = centre;
        ForecastLattice& l = r->lattice;
        l.lats_deg = shape.lats_deg;
        l.lons_deg = shape.lons_deg;
        l.base_time = run;
        std::set<UtcSeconds> others = passed_over;
        others.insert(seen.begin(), seen.end());
        others.erase(run);
        l.other_runs.assign(others.begin(), others.end());
        l.n_files = static_cast<long>(files.size());
        l.n_files_read = n_files_read;
        l.n_messages = n_messages;
        l.n_messages_decoded = n_decoded;
        r->messages = std::move(messages);
        r->file_names = names;
        r->outside = outside_points;
        r->launch_altitude_m = launch_altitude_m;
        out.m_runs.push_back(std::move(r));
    }
    return out;
}

std::vector<UtcSeconds> ForecastLatticeSet::runs() const {
    std::vector<UtcSeconds> r;
    for (const auto& run : m_runs) r.push_back(run->lattice.base_time);
    return r;
}

UtcSeconds ForecastLatticeSet::run_for(UtcSeconds launch_time) const {
    const std::set<UtcSeconds> all(m_all_runs.begin(), m_all_runs.end());
    const UtcSeconds r = select_run(all, launch_time, m_base);
    for (const auto& run : m_runs)
        if (run->lattice.base_time == r) return r;
    throw DataError(
        fmt::format("the forecast run {} that a launch at {} uses was not decoded (the window decoded "
                    "runs issued up to its last launch)",
                    format_iso8601(r), format_iso8601(launch_time)));
}

ForecastLatticeSet::Run& ForecastLatticeSet::run(UtcSeconds base) const {
    for (const auto& r : m_runs)
        if (r->lattice.base_time == base) {
            if (r->taken) throw DataError("the lattice of forecast run " + format_iso8601(base) + " was moved out");
            std::call_once(r->assembled, [&] { r->assemble(); });
            return *r;
        }
    throw DataError("the forecast run " + format_iso8601(base) + " was not decoded");
}

const ForecastLattice& ForecastLatticeSet::lattice(UtcSeconds base) const { return run(base).lattice; }

void ForecastLatticeSet::assemble_all(int threads) const {
    std::atomic<std::size_t> next{0};
    const auto worker = [&] {
        for (std::size_t i = next++; i < m_runs.size(); i = next++) {
            Run& r = *m_runs[i];
            if (r.taken) continue;
            try {
                std::call_once(r.assembled, [&] { r.assemble(); });
            } catch (...) {
                // said at the run's first use (lattice, field_for), where call_once tries it again
            }
        }
    };
    std::vector<std::jthread> pool;
    for (int t = 1; t < std::min<int>(threads, static_cast<int>(m_runs.size())); ++t) pool.emplace_back(worker);
    worker();
}

namespace {

void check_run_usable(const ForecastLattice& l, std::size_t centre, const std::string& missing_at_centre,
                      UtcSeconds launch_time, double time_margin_s) {
    if (l.sites[centre].empty())
        throw DataError(fmt::format("no step of the forecast run {} has a complete profile at the launch site{}",
                                    format_iso8601(l.base_time),
                                    missing_at_centre.empty() ? std::string{} : " (" + missing_at_centre + ")"));
    check_covers_launch(l.sites[centre], l.base_time, launch_time, time_margin_s);
}

}  // namespace

std::shared_ptr<const AreaAtmosphereField> ForecastLatticeSet::field_for(UtcSeconds launch_time,
                                                                         double time_margin_s) const {
    Run& r = run(run_for(launch_time));
    check_run_usable(r.lattice, r.centre, r.missing_at_centre, launch_time, time_margin_s);
    std::call_once(r.field_once, [&] { r.field = std::make_shared<const AreaAtmosphereField>(r.lattice); });
    return r.field;
}

ForecastLattice ForecastLatticeSet::take_lattice(UtcSeconds launch_time, double time_margin_s) {
    Run& r = run(run_for(launch_time));
    check_run_usable(r.lattice, r.centre, r.missing_at_centre, launch_time, time_margin_s);
    r.taken = true;
    return std::move(r.lattice);
}

ForecastLattice load_forecast_lattice(const std::vector<fs::path>& paths, double lat_deg, double lon_deg,
                                      UtcSeconds launch_time, double launch_altitude_m,
                                      std::optional<UtcSeconds> base_time, const ForecastArea& area,
                                      double time_margin_s, const ForecastDecoding& decoding) {
    ForecastLatticeSet set = decode_forecast_lattices(paths, lat_deg, lon_deg, launch_time, launch_time,
                                                      launch_altitude_m, base_time, area, decoding);
    return set.take_lattice(launch_time, time_margin_s);
}

LatticeData lattice_data(const ForecastLattice& lattice) {
    LatticeData d;
    const std::size_t n_lat = lattice.lats_deg.size(), n_lon = lattice.lons_deg.size();
    if (lattice.sites.size() != n_lat * n_lon) return d;
    std::size_t i_lo = n_lat, i_hi = 0, j_lo = n_lon, j_hi = 0;
    for (std::size_t i = 0; i < n_lat; ++i)
        for (std::size_t j = 0; j < n_lon; ++j) {
            if (lattice.sites[i * n_lon + j].empty()) continue;
            i_lo = std::min(i_lo, i);
            i_hi = std::max(i_hi, i);
            j_lo = std::min(j_lo, j);
            j_hi = std::max(j_hi, j);
        }
    if (i_lo == n_lat) return d;
    d.any = true;
    d.lat_lo_deg = lattice.lats_deg[i_lo];
    d.lat_hi_deg = lattice.lats_deg[i_hi];
    d.lon_lo_deg = lattice.lons_deg[j_lo];
    d.lon_hi_deg = lattice.lons_deg[j_hi];
    d.south_edge = i_lo == 0;
    d.north_edge = i_hi + 1 == n_lat;
    d.west_edge = j_lo == 0;
    d.east_edge = j_hi + 1 == n_lon;
    return d;
}

AreaAtmosphereField::AreaAtmosphereField(ForecastLattice lattice)
    : m_lattice(std::move(lattice)), m_data(lattice_data(m_lattice)) {
    const auto& l = m_lattice;
    if (l.lats_deg.size() < 2 || l.lons_deg.size() < 2 || l.sites.size() != l.lats_deg.size() * l.lons_deg.size())
        throw DataError("the forecast lattice needs at least 2 x 2 points");
    for (const auto& site : l.sites)
        m_fields.push_back(site.empty() ? nullptr : std::make_unique<model::ProfileAtmosphereField>(site));
}

model::AtmosphereSample AreaAtmosphereField::at(double lat_deg, double lon_deg, double altitude_m,
                                                double time_s) const {
    const auto& la = m_lattice.lats_deg;
    const auto& lo = m_lattice.lons_deg;
    auto leaves = [&] {
        // Where the forecast's grid ends inside the decoded area, the box of the points with a profile is
        // named too: a wider decode would not hold the flight.
        const std::string data =
            m_data.whole() || !m_data.any
                ? std::string()
                : fmt::format("; the forecast's profiles hold {:.2f}..{:.2f}N, {:.2f}..{:.2f}E of it{}",
                              m_data.lat_lo_deg, m_data.lat_hi_deg, m_data.lon_lo_deg, m_data.lon_hi_deg,
                              m_data.reaches_edge() ? "" : ": the forecast files' grid ends there");
        return DataError(
            fmt::format("the trajectory leaves the forecast area at {:.4f}N {:.4f}E (decoded area {:.2f}..{:.2f}N, "
                        "{:.2f}..{:.2f}E{})",
                        lat_deg, lon_deg, la.front(), la.back(), lo.front(), lo.back(), data));
    };
    if (!(lat_deg >= la.front() && lat_deg <= la.back() && lon_deg >= lo.front() && lon_deg <= lo.back()))
        throw leaves();
    // The lattice is evenly spaced: std::upper_bound's index, found from where it would be.
    const std::size_t i = std::min<std::size_t>(
        upper_bound_from(la, lat_deg, even_guess(la.front(), la.back(), la.size(), lat_deg)), la.size() - 1);
    const std::size_t j = std::min<std::size_t>(
        upper_bound_from(lo, lon_deg, even_guess(lo.front(), lo.back(), lo.size(), lon_deg)), lo.size() - 1);
    const double wy = (lat_deg - la[i - 1]) / (la[i] - la[i - 1]);
    const double wx = (lon_deg - lo[j - 1]) / (lo[j] - lo[j - 1]);
    const std::size_t n_lon = lo.size();
    const std::array<std::size_t, 4> corner{(i - 1) * n_lon + (j - 1), (i - 1) * n_lon + j, i * n_lon + (j - 1),
                                            i * n_lon + j};
    const std::array<double, 4> weight{(1 - wy) * (1 - wx), (1 - wy) * wx, wy * (1 - wx), wy * wx};
    model::AtmosphereSample s;
    double ln_p = 0.0;
    for (std::size_t k = 0; k < 4; ++k) {
        const auto& f = m_fields[corner[k]];
        if (!f) throw leaves();
        const model::ProfileAtmosphereField::LogSample c = f->log_sample(altitude_m, time_s);
        s.u_m_s += weight[k] * c.u_m_s;
        s.v_m_s += weight[k] * c.v_m_s;
        s.temperature_k += weight[k] * c.temperature_k;
        ln_p += weight[k] * c.ln_pressure;
    }
    s.pressure_pa = std::exp(ln_p);
    s.density_kg_m3 = s.pressure_pa / (constants::r_air_j_kg_k * s.temperature_k);
    return s;
}

}  // namespace bdisp::forecast
