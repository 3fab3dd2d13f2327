#include "ingest/grib_writer.hpp"

#include "ingest/codes.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <utility>

namespace bdisp::ingest {

namespace {

void set_long(codes_handle* h, const char* key, long v) { check(codes_set_long(h, key, v), "cannot set", {}, 0, key); }
void set_double(codes_handle* h, const char* key, double v) {
    check(codes_set_double(h, key, v), "cannot set", {}, 0, key);
}
void set_string(codes_handle* h, const char* key, const std::string& v) {
    std::size_t len = v.size();
    check(codes_set_string(h, key, v.c_str(), &len), "cannot set", {}, 0, key);
}

std::string sample_name(int edition, const GridDefinition& grid) {
    if (grid.kind == GridDefinition::Kind::regular_ll) return fmt::format("regular_ll_pl_grib{}", edition);
    return fmt::format("reduced_gg_pl_{}_grib{}", grid.gaussian_n, edition);
}

}  // namespace

struct GribWriter::Impl {
    int edition = 1;
    long bits = 16;
    CodesHandle base;
    // One prepared handle per (type, paramId): only level, date, step and values change per message.
    std::map<std::pair<std::string, long>, CodesHandle> prepared;
    std::map<std::pair<std::string, long>, CodesHandle> pristine;  // never encoded: cloned for constant fields
    std::vector<double> lats, lons;

    codes_handle* handle_for(const std::string& type, long param_id) {
        auto key = std::make_pair(type, param_id);
        auto it = prepared.find(key);
        if (it != prepared.end()) return it->second.get();
        CodesHandle h(codes_handle_clone(base.get()));
        if (!h) throw GribError("cannot clone the GRIB sample handle", CODES_INTERNAL_ERROR, {}, 0, {});
        set_string(h.get(), "type", type);
        set_long(h.get(), "paramId", param_id);
        set_string(h.get(), "typeOfLevel", "isobaricInhPa");
        set_string(h.get(), "stepUnits", "h");
        pristine.emplace(key, CodesHandle(codes_handle_clone(h.get())));
        return prepared.emplace(key, std::move(h)).first->second.get();
    }

    codes_handle* pristine_for(const std::string& type, long param_id) {
        handle_for(type, param_id);
        return pristine.at(std::make_pair(type, param_id)).get();
    }
};

GribWriter::GribWriter(int edition, const GridDefinition& grid, long bits_per_value)
    : m_impl(std::make_unique<Impl>()) {
    if (edition != 1 && edition != 2) throw DataError(fmt::format("GRIB edition must be 1 or 2, not {}", edition));
    if (bits_per_value < 1 || bits_per_value > 32)
        throw DataError(fmt::format("bits per value must be in 1..32, not {}", bits_per_value));
    m_impl->edition = edition;
    m_impl->bits = bits_per_value;
    const std::string sample = sample_name(edition, grid);
    m_impl->base.reset(codes_grib_handle_new_from_samples(nullptr, sample.c_str()));
    if (!m_impl->base)
        throw DataError(
            fmt::format("ecCodes has no sample '{}' (reduced Gaussian N must be one of ecCodes' "
                        "samples: 32, 48, 64, 80, 96, 128, ...)",
                        sample));
    codes_handle* h = m_impl->base.get();
    if (edition == 2) {
        set_long(h, "setLocalDefinition", 1);
        set_long(h, "localDefinitionNumber", 1);
    }
    set_string(h, "centre", "ecmf");
    set_string(h, "class", "od");
    set_string(h, "stream", "oper");
    set_string(h, "expver", "0001");
    if (grid.kind == GridDefinition::Kind::regular_ll) {
        const double step = grid.step_deg;
        const long ni = std::lround((grid.east_deg - grid.west_deg) / step) + 1;
        const long nj = std::lround((grid.north_deg - grid.south_deg) / step) + 1;
        if (ni < 2 || nj < 2 || std::abs((ni - 1) * step - (grid.east_deg - grid.west_deg)) > 1e-6 ||
            std::abs((nj - 1) * step - (grid.north_deg - grid.south_deg)) > 1e-6)
            throw DataError(fmt::format("the area {}/{}/{}/{} (N/W/S/E) is not a whole number of {} degree steps",
                                        grid.north_deg, grid.west_deg, grid.south_deg, grid.east_deg, step));
        set_long(h, "Ni", ni);
        set_long(h, "Nj", nj);
        if (edition == 2) set_long(h, "numberOfDataPoints", ni * nj);  // GRIB1 derives it, GRIB2 stores it
        set_double(h, "latitudeOfFirstGridPointInDegrees", grid.north_deg);
        set_double(h, "longitudeOfFirstGridPointInDegrees", grid.west_deg);
        set_double(h, "latitudeOfLastGridPointInDegrees", grid.south_deg);
        set_double(h, "longitudeOfLastGridPointInDegrees", grid.east_deg);
        set_double(h, "iDirectionIncrementInDegrees", step);
        set_double(h, "jDirectionIncrementInDegrees", step);
    }
    long n_values = 0;
    check(codes_get_long(h, "numberOfPoints", &n_values), "cannot read", {}, 0, "numberOfPoints");
    {
        const std::vector<double> zeros(static_cast<std::size_t>(n_values), 0.0);
        check(codes_set_double_array(h, "values", zeros.data(), zeros.size()), "cannot set", {}, 0, "values");
    }
    int rc = 0;
    CodesIterator it(codes_grib_iterator_new(h, 0, &rc));
    check(rc, "cannot iterate the grid of the GRIB sample");
    m_impl->lats.reserve(static_cast<std::size_t>(n_values));
    m_impl->lons.reserve(static_cast<std::size_t>(n_values));
    double lat = 0, lon = 0, value = 0;
    while (codes_grib_iterator_next(it.get(), &lat, &lon, &value)) {
        m_impl->lats.push_back(lat);
        m_impl->lons.push_back(lon);
    }
    // Only now: on the GRIB1 reduced Gaussian sample, setting bitsPerValue empties the values.
    set_long(h, "bitsPerValue", bits_per_value);
}

GribWriter::~GribWriter() = default;
GribWriter::GribWriter(GribWriter&&) noexcept = default;
GribWriter& GribWriter::operator=(GribWriter&&) noexcept = default;

const std::vector<double>& GribWriter::latitudes_deg() const noexcept { return m_impl->lats; }
const std::vector<double>& GribWriter::longitudes_deg() const noexcept { return m_impl->lons; }

void GribWriter::encode(const MessageMeta& meta, std::span<const double> values, std::string& out) {
    if (values.size() != m_impl->lats.size())
        throw DataError(
            fmt::format("GRIB writer got {} values for a grid of {} points", values.size(), m_impl->lats.size()));
    // ecCodes keeps packing state in a handle: a constant field is packed with 0 bits and keeps the
    // binary scale factor of whatever the handle encoded before (a read-only key). So a constant
    // field is encoded from a fresh clone of the prepared handle's pristine copy, and any other
    // field by the prepared handle with its bits per value reset: the bytes depend on this
    // message's values only, whatever was encoded before or on which thread (tested).
    const bool constant = std::adjacent_find(values.begin(), values.end(), std::not_equal_to<>()) == values.end();
    codes_handle* prepared = m_impl->handle_for(meta.type, meta.param_id);
    CodesHandle fresh;
    if (constant) {
        fresh.reset(codes_handle_clone(m_impl->pristine_for(meta.type, meta.param_id)));
        if (!fresh) throw GribError("cannot clone the GRIB template handle", CODES_INTERNAL_ERROR, {}, 0, {});
    }
    codes_handle* h = constant ? fresh.get() : prepared;
    if (!constant) set_long(h, "bitsPerValue", m_impl->bits);
    set_long(h, "dataDate", grib_date(meta.base_time));
    set_long(h, "dataTime", grib_time(meta.base_time));
    set_long(h, "level", meta.level_hpa);
    set_long(h, "step", meta.step_h);
    check(codes_set_double_array(h, "values", values.data(), values.size()), "cannot set", {}, 0, "values");
    const void* bytes = nullptr;
    std::size_t size = 0;
    check(codes_get_message(h, &bytes, &size), "cannot encode the GRIB message");
    out.append(static_cast<const char*>(bytes), size);
}

}  // namespace bdisp::ingest
