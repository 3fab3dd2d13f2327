#include "ingest/grib_decoder.hpp"

#include "ingest/grib_file.hpp"

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>

namespace bdisp::ingest {

SiteDecoder::SiteDecoder(double site_lat_deg, double site_lon_deg, DecodeOptions options)
    : SiteDecoder(std::vector<SitePosition>{{site_lat_deg, site_lon_deg}}, options) {}

SiteDecoder::SiteDecoder(const std::vector<SitePosition>& sites, DecodeOptions options)
    : m_options(options), m_concepts(std::make_shared<ConceptCache>()), m_templates(std::make_shared<TemplateCache>()) {
    if (sites.empty()) throw DataError("a site decoder needs at least one site");
    for (const SitePosition& s : sites) {
        if (!(s.lat_deg >= -90.0 && s.lat_deg <= 90.0))
            throw DataError(fmt::format("site latitude {} is outside -90..90 degrees", s.lat_deg));
        if (!(s.lon_deg >= -360.0 && s.lon_deg <= 360.0))
            throw DataError(fmt::format("site longitude {} is outside -360..360 degrees", s.lon_deg));
        m_caches.push_back(std::make_shared<SiteWeightCache>(s.lat_deg, s.lon_deg, options.interp));
    }
}

namespace {

// The field value at the site: the weighted sum of the few grid values, read one by one (for
// simple packing ecCodes decodes only those; other packings decode the field once).
// X, the unsigned integer of nbits (1..32) bits at bit position `bit` of the big-endian bit stream.
std::uint64_t read_bits(const unsigned char* data, std::uint64_t bit, unsigned nbits) {
    std::uint64_t byte = bit >> 3;
    const unsigned skip = static_cast<unsigned>(bit & 7U);
    std::uint64_t acc = 0;
    const unsigned n_bytes = (skip + nbits + 7) / 8;  // at most 5
    for (unsigned i = 0; i < n_bytes; ++i) acc = (acc << 8) | data[byte + i];
    const unsigned drop = n_bytes * 8 - skip - nbits;
    return (acc >> drop) & ((std::uint64_t{1} << nbits) - 1);
}

// Simple packing without a bitmap (most upper-air fields): decode only the stencil's values,
// Y = (R + X 2^E) 10^-D (WMO FM 92 GRIB2 regulation 92.9.4; GRIB1 the same), from the message
// bytes. ecCodes 2.28's codes_get_double_elements decodes the whole field, which on a global
// 0.25-degree grid costs ten times the reading of the message. False when not applicable.
// The packing is read from ecCodes' keys: for a field of a multi-field message, whose bytes bdisp
// rebuilt (GribMessage::simple is read from the bytes of single-field messages, with no key).
bool simple_packing_elements(codes_handle* h, const SiteWeights& w, double* out) {
    long edition = 0, drt = -1, bpv = 0, offset = 0, e = 0, d = 0, n_values = 0, n_points = 0, bitmap = 0;
    if (codes_get_long(h, "edition", &edition) != CODES_SUCCESS) return false;
    if (edition == 2) {
        if (codes_get_long(h, "dataRepresentationTemplateNumber", &drt) != CODES_SUCCESS || drt != 0) return false;
    } else {
        char packing[64];
        size_t len = sizeof packing;
        if (codes_get_string(h, "packingType", packing, &len) != CODES_SUCCESS ||
            std::strcmp(packing, "grid_simple") != 0)
            return false;
    }
    if (codes_get_long(h, "bitmapPresent", &bitmap) != CODES_SUCCESS || bitmap != 0) return false;
    double r = 0.0;
    if (codes_get_long(h, "bitsPerValue", &bpv) != CODES_SUCCESS || bpv < 0 || bpv > 32 ||
        codes_get_long(h, "offsetBeforeData", &offset) != CODES_SUCCESS ||
        codes_get_double(h, "referenceValue", &r) != CODES_SUCCESS ||
        codes_get_long(h, "binaryScaleFactor", &e) != CODES_SUCCESS ||
        codes_get_long(h, "decimalScaleFactor", &d) != CODES_SUCCESS ||
        codes_get_long(h, "numberOfValues", &n_values) != CODES_SUCCESS ||
        codes_get_long(h, "numberOfDataPoints", &n_points) != CODES_SUCCESS || n_values != n_points)
        return false;
    const void* msg = nullptr;
    size_t size = 0;
    if (codes_get_message(h, &msg, &size) != CODES_SUCCESS) return false;
    const auto* bytes = static_cast<const unsigned char*>(msg);
    const std::uint64_t data_bits = static_cast<std::uint64_t>(n_values) * static_cast<std::uint64_t>(bpv);
    if (static_cast<std::uint64_t>(offset) + (data_bits + 7) / 8 > size) return false;
    SimplePacking p;
    p.reference = r;
    p.binary_scale = static_cast<int>(e);
    p.decimal_scale = static_cast<int>(d);
    for (std::size_t k = 0; k < w.index.size(); ++k) {
        const auto i = static_cast<std::uint64_t>(w.index[k]);
        if (w.index[k] < 0 || static_cast<long>(i) >= n_values) return false;
        const std::uint64_t x =
            bpv == 0 ? 0 : read_bits(bytes + offset, i * static_cast<std::uint64_t>(bpv), static_cast<unsigned>(bpv));
        out[k] = p.value(x);
    }
    return true;
}

}  // namespace

namespace detail {

bool decode_simple_elements(codes_handle* h, const std::vector<int>& index, std::vector<double>& out) {
    SiteWeights w;
    w.index = index;
    out.assign(index.size(), 0.0);
    return simple_packing_elements(h, w, out.data());
}

}  // namespace detail

namespace {

// nullopt when the field is missing (bitmap) at every point around the site.
// `field`: a buffer for a whole field's values, reused from message to message.
std::optional<double> site_value(const GribFile& grib, GribMessage& msg, const SiteWeights& w,
                                 std::vector<double>& field) {
    const std::string& file = grib.path();
    const long index = msg.index;
    constexpr std::size_t max_points = 8;
    std::array<double, max_points> vals{};
    const std::size_t n = w.index.size();
    if (n == 0 || n > max_points)
        throw DataError(fmt::format("{}, message {}: bad interpolation stencil", file, index));
    const bool simple = grib.simple_values(msg, w.index.data(), n, vals.data());
    if (!simple) grib.open_handle(msg);  // a message of a known template may have none yet
    codes_handle* h = msg.get();
    if (msg.headers_only && !simple)  // a partial handle has no values for ecCodes to decode
        throw DataError(fmt::format("{}, message {}: a stencil point is outside its {} values", file, index,
                                    msg.simple ? msg.simple->n_values : 0));
    if (simple || simple_packing_elements(h, w, vals.data())) {
        double sum = 0.0;
        for (std::size_t k = 0; k < n; ++k) sum += w.weight[k] * vals[k];
        return sum;
    }
    long bitmap = 0;
    double missing = 0.0;
    const bool has_bitmap = codes_get_long(h, "bitmapPresent", &bitmap) == CODES_SUCCESS && bitmap != 0;
    // ecCodes 2.28 decodes the whole field for element access too. With a bitmap or complex packing
    // its element access cost twice its whole decode (bench_ingest --packings: 41-51 against 91-102
    // messages/s on a global 0.25-degree field), so there the field is decoded once and the stencil's
    // values taken from it; CCSDS and JPEG 2000 cost the same either way and keep element access.
    char packing[64] = {};
    size_t packing_len = sizeof packing;
    const bool complex = codes_get_string(h, "packingType", packing, &packing_len) == CODES_SUCCESS &&
                         std::strncmp(packing, "grid_complex", 12) == 0;
    if (has_bitmap || complex) {
        size_t size = 0;
        check(codes_get_size(h, "values", &size), "cannot read the number of values", file, index, "values");
        field.resize(size);
        check(codes_get_double_array(h, "values", field.data(), &size), "cannot decode the values", file, index,
              "values");
        for (std::size_t k = 0; k < n; ++k) {
            if (w.index[k] < 0 || static_cast<std::size_t>(w.index[k]) >= size)
                throw DataError(
                    fmt::format("{}, message {}: a stencil point is outside its {} values", file, index, size));
            vals[k] = field[static_cast<std::size_t>(w.index[k])];
        }
    } else {
        check(codes_get_double_elements(h, "values", w.index.data(), static_cast<long>(n), vals.data()),
              "cannot decode the values", file, index, "values");
    }
    if (has_bitmap)
        check(codes_get_double(h, "missingValue", &missing), "cannot read key", file, index, "missingValue");
    double sum = 0.0, wsum = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
        if (has_bitmap && vals[k] == missing) continue;
        sum += w.weight[k] * vals[k];
        wsum += w.weight[k];
    }
    if (wsum <= 0.0) return std::nullopt;
    return sum / wsum;
}

}  // namespace

// Simple-packed fields are read up to their packed values only, and then the stencil's values
// alone (docs/ingest.md, "The byte floor"). Not for the nearest point of a regular grid: ecCodes' nearest search, which
// chooses it, reads the field's values.
FileDecodeResult SiteDecoder::decode_file(const std::filesystem::path& path,
                                          const std::function<void(long)>& on_message,
                                          const std::optional<ReferenceWindow>& window) const {
    GribFile file(path, m_options.headers_only && m_options.interp == InterpMethod::bilinear);
    return std::move(decode(file, on_message, true, window).sites.front());
}

SitesDecodeResult SiteDecoder::decode_sites(const std::filesystem::path& path,
                                            const std::function<void(long)>& on_message,
                                            const std::optional<ReferenceWindow>& window) const {
    GribFile file(path, m_options.headers_only && m_options.interp == InterpMethod::bilinear);
    return decode(file, on_message, m_caches.size() == 1, window);
}

FileDecodeResult SiteDecoder::decode_bytes(const unsigned char* data, std::size_t size, const std::string& name) const {
    GribFile file(data, size, name, m_options.headers_only && m_options.interp == InterpMethod::bilinear);
    return std::move(decode(file, {}, true).sites.front());
}

SitesDecodeResult SiteDecoder::decode(GribFile& file, const std::function<void(long)>& on_message,
                                      bool each_site_throws, const std::optional<ReferenceWindow>& window) const {
    const std::size_t n_sites = m_caches.size();
    SitesDecodeResult all;
    all.sites.resize(n_sites);
    all.errors.resize(n_sites);
    for (auto& out : all.sites) out.path = file.path();
    const std::string& path = file.path();
    const SelectOptions select{m_options.analysis_from_step0};
    std::shared_ptr<const std::vector<double>> last_pv;
    std::vector<double> field;  // a whole field decoded by ecCodes (site_value), reused
    if (on_message) on_message(1);
    // A message of a kind seen before (its header template) whose grid has every site's weights is
    // classified from what ecCodes said of that kind and decoded from its bytes, without an ecCodes
    // handle (docs/ingest.md, "Header templates"); `take` decides it from the message's bytes.
    std::vector<std::shared_ptr<const SiteWeights>> known_weights(n_sites);
    std::optional<HeaderTemplate> header;
    std::optional<Classification> known;
    // A message outside the window of reference times asked for is passed over (and counted).
    const auto in_window = [&](const GribFieldBytes& field) {
        const std::optional<std::int64_t> t = reference_time_s(field.bytes);
        if (!t || (*t >= window->first_s && *t <= window->last_s)) return true;
        for (auto& out : all.sites) {
            ++out.n_messages;
            ++out.n_skipped;
            ++out.skip_reasons["reference time outside the runs asked for"];
        }
        return false;
    };
    auto take = [&](const GribFieldBytes& field) {
        header.reset();
        known.reset();
        if (window && !in_window(field)) return GribFile::Take::skip;
        if (!field.simple || !m_options.header_templates) return GribFile::Take::handle;
        header = header_template(field.bytes);
        if (!header) return GribFile::Take::handle;
        const std::optional<MessageKeys> keys = m_templates->find(*header);
        if (!keys) return GribFile::Take::handle;
        known = classify_keys(*keys, header->level, select, path, file.messages_read() + 1);
        for (std::size_t s = 0; known && known->slot && s < n_sites; ++s)
            if (!(known_weights[s] = m_caches[s]->find(field.grid_key))) known.reset();
        return known ? GribFile::Take::bytes : GribFile::Take::handle;
    };
    while (auto msg = file.next_message(take)) {
        for (auto& out : all.sites) ++out.n_messages;
        Classification c;
        if (known) {
            c = std::move(*known);
        } else {
            MessageKeys read;
            c = classify_message(msg->get(), select, path, msg->index, m_concepts.get(), &read);
            if (header) m_templates->learn(*header, read);
            known_weights.assign(n_sites, nullptr);
        }
        if (!c.slot) {
            for (auto& out : all.sites) {
                ++out.n_skipped;
                ++out.skip_reasons[c.skip_reason];
            }
            if (on_message) on_message(msg->index + 1);
            continue;
        }
        std::shared_ptr<const std::vector<double>> pv;
        codes_handle* h = msg->get();  // null for a message of a known template (never hybrid)
        if (c.slot->level_type == LevelType::hybrid) {
            size_t n_pv = 0;
            if (codes_get_size(h, "pv", &n_pv) == CODES_SUCCESS && n_pv > 0) {
                std::vector<double> a(n_pv);
                check(codes_get_double_array(h, "pv", a.data(), &n_pv), "cannot read the PV array", path, msg->index,
                      "pv");
                if (!last_pv || *last_pv != a) last_pv = std::make_shared<const std::vector<double>>(std::move(a));
                pv = last_pv;
            }
        }
        for (std::size_t s = 0; s < n_sites; ++s) {
            if (!all.errors[s].empty()) continue;  // this site failed on an earlier message
            FileDecodeResult& out = all.sites[s];
            std::optional<double> value;
            try {
                const auto weights =
                    known_weights[s] ? known_weights[s] : m_caches[s]->weights(h, msg->grid_key, path, msg->index);
                value = site_value(file, *msg, *weights, field);
            } catch (const Error& e) {
                if (each_site_throws) throw;
                all.errors[s] = e.what();
                out = FileDecodeResult{};
                out.path = path;
                continue;
            }
            if (!value) {
                ++out.n_skipped;
                ++out.skip_reasons["missing at the site (bitmap)"];
                long n_values = -1, n_points = -1;
                codes_handle* opened = msg->get();  // site_value opened it to read the bitmap
                const bool counted = codes_get_long(opened, "numberOfValues", &n_values) == CODES_SUCCESS &&
                                     codes_get_long(opened, "numberOfDataPoints", &n_points) == CODES_SUCCESS;
                out.notes.push_back(fmt::format(
                    "message {}, {} at {}, is not stored: its bitmap marks every grid point around the site missing{}",
                    msg->index, c.slot->variable, level_text(c.slot->level_type, c.slot->level),
                    counted ? fmt::format(" ({} of the field's {} points have a value)", n_values, n_points)
                            : std::string()));
                continue;
            }
            FieldValue fv;
            fv.key = c.slot->key;
            fv.level_type = c.slot->level_type;
            fv.level = c.slot->level;
            fv.variable = c.slot->variable;
            fv.message_index = msg->index;
            fv.file = path;
            fv.value = *value;
            fv.pv = pv;
            out.values.push_back(std::move(fv));
            ++out.n_used;
        }
        if (on_message) on_message(msg->index + 1);
    }
    const std::string hash = file.content_hash();  // the file is read to its end now
    for (auto& out : all.sites) out.content_hash = hash;
    return all;
}

std::string nothing_used_text(const FileDecodeResult& r) {
    // A wanted field missing at the site has its own note (FileDecodeResult::notes).
    if (r.n_used > 0 || r.n_messages == 0 || !r.notes.empty()) return {};
    std::string found;
    for (const auto& [reason, n] : r.skip_reasons)
        found += fmt::format("{}{} ({} message{})", found.empty() ? "" : ", ", reason, n, n == 1 ? "" : "s");
    return fmt::format(
        "{}: none of its {} message{} is a field bdisp uses (found: {}); bdisp needs u, v, t and z or "
        "gh on pressure levels, or t, u, v, q on model levels with lnsp and the surface z",
        r.path, r.n_messages, r.n_messages == 1 ? "" : "s", found);
}

FileDecodeResult decode_file(const std::filesystem::path& path, double site_lat_deg, double site_lon_deg,
                             const DecodeOptions& options) {
    return SiteDecoder(site_lat_deg, site_lon_deg, options).decode_file(path);
}

}  // namespace bdisp::ingest
