#include "ingest/message_info.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string_view>

namespace bdisp::ingest {

namespace detail {

std::string get_string(codes_handle* h, const char* key, const std::string& file, long index) {
    char buf[256];
    size_t len = sizeof buf;
    check(codes_get_string(h, key, buf, &len), "cannot read key", file, index, key);
    return std::string(buf);
}

long get_long(codes_handle* h, const char* key, const std::string& file, long index) {
    long v = 0;
    check(codes_get_long(h, key, &v), "cannot read key", file, index, key);
    return v;
}

double get_double(codes_handle* h, const char* key, const std::string& file, long index) {
    double v = 0;
    check(codes_get_double(h, key, &v), "cannot read key", file, index, key);
    return v;
}

bool has_key(codes_handle* h, const char* key) {
    if (codes_is_defined(h, key) == 0) return false;
    int rc = 0;
    const int missing = codes_is_missing(h, key, &rc);
    return rc == CODES_SUCCESS && missing == 0;
}

}  // namespace detail

namespace {

bool one_of(std::string_view s, std::initializer_list<std::string_view> list) {
    for (auto x : list)
        if (s == x) return true;
    return false;
}

// Pressure of an isobaric level in Pa. GRIB2 codes the surface value as scaled * 10^-scale in Pa
// (code table 4.5, type 100), which keeps fractional stratospheric levels exact; GRIB1 and the
// fallback use `level` in the unit typeOfLevel says.
double isobaric_level_pa(codes_handle* h, bool in_hpa, long edition, const std::string& file, long index) {
    if (edition == 2 && detail::has_key(h, "scaledValueOfFirstFixedSurface") &&
        detail::has_key(h, "scaleFactorOfFirstFixedSurface")) {
        const double scaled = detail::get_double(h, "scaledValueOfFirstFixedSurface", file, index);
        const long factor = detail::get_long(h, "scaleFactorOfFirstFixedSurface", file, index);
        return scaled * std::pow(10.0, -static_cast<double>(factor));
    }
    const double level = detail::get_double(h, "level", file, index);
    return in_hpa ? level * 100.0 : level;
}

}  // namespace

namespace {

// The coded keys the three concepts depend on, or empty when the message is of a kind whose
// concepts may depend on more (chemical, aerosol, statistical templates other than 8 and 11).
std::string concept_identity(codes_handle* h) {
    auto raw = [h](const char* key) {
        long v = -1;
        if (codes_get_long(h, key, &v) != CODES_SUCCESS) v = -1;
        return v;
    };
    const long edition = raw("edition");
    std::string id = std::to_string(edition);
    auto add = [&id, &raw](const char* key) {
        id += ':';
        id += std::to_string(raw(key));
    };
    add("centre");
    add("subCentre");
    // The level value enters except on pressure (GRIB1 100, 210) and model levels (GRIB1 109,
    // GRIB2 105), where neither concept depends on it (GRIB2 pressure keeps it: 1 hPa is
    // isobaricInhPa, 10 Pa isobaricInPa). Dropping it there makes one evaluation serve a whole
    // 137-level column.
    if (edition == 1) {
        for (const char* k : {"table2Version", "indicatorOfParameter", "indicatorOfTypeOfLevel",
                              "dataRepresentationType", "timeRangeIndicator", "localDefinitionNumber"})
            add(k);
        const long type = raw("indicatorOfTypeOfLevel");
        if (type != 100 && type != 109 && type != 210) add("level");
        return id;
    }
    const long pdt = raw("productDefinitionTemplateNumber");
    if (pdt != 0 && pdt != 1 && pdt != 8 && pdt != 11) return {};
    id += ":pdt" + std::to_string(pdt);
    for (const char* k :
         {"discipline", "parameterCategory", "parameterNumber", "typeOfFirstFixedSurface", "typeOfSecondFixedSurface",
          "gridDefinitionTemplateNumber", "tablesVersion", "localTablesVersion"})
        add(k);
    if (raw("typeOfFirstFixedSurface") != 105)
        for (const char* k : {"scaleFactorOfFirstFixedSurface", "scaledValueOfFirstFixedSurface",
                              "scaleFactorOfSecondFixedSurface", "scaledValueOfSecondFixedSurface"})
            add(k);
    if (pdt == 8 || pdt == 11) add("typeOfStatisticalProcessing");
    return id;
}

// shortName of the variables bdisp reads on one-surface pressure and model levels of ECMWF's GRIB2,
// without ecCodes' parameter tables: the first shortName ecCodes evaluates in a process parses
// them (grib2/shortName.def and localConcepts/ecmf/shortName.def, 635 kB, ~50 ms), more than a
// prediction from a small file costs otherwise. For such a message (centre 98, discipline 0,
// product template 4.0 or 4.1, first fixed surface 100 or 105, second 255) those tables hold one
// entry that matches each of these parameters, the plain one: t (0, 0, 0), q (0, 1, 0), u (0, 2,
// 2), v (0, 2, 3), z (0, 3, 4), gh (0, 3, 5), and lnsp (0, 3, 25) on model levels (ecmf). Every
// other entry of the same numbers needs another surface (103: 2t, 10u, 2sh; 1: orog) or template
// (9: ptsa_*; statistical processing: mx2t*), which these messages do not have (read from the
// ecCodes 2.28 definitions; test RealData.ConceptCacheGivesWhatEcCodesGivesForEveryMessage).
// nullopt for any other message: ecCodes decides.
std::optional<std::string> short_name_from_numbers(codes_handle* h) {
    auto raw = [h](const char* key) {
        long v = -1;
        if (codes_get_long(h, key, &v) != CODES_SUCCESS) v = -1;
        return v;
    };
    if (raw("edition") != 2 || raw("centre") != 98 || raw("discipline") != 0) return std::nullopt;
    const long pdt = raw("productDefinitionTemplateNumber");
    const long type1 = raw("typeOfFirstFixedSurface");
    if ((pdt != 0 && pdt != 1) || (type1 != 100 && type1 != 105) || raw("typeOfSecondFixedSurface") != 255)
        return std::nullopt;
    const long category = raw("parameterCategory"), number = raw("parameterNumber");
    if (category == 0 && number == 0) return "t";
    if (category == 1 && number == 0) return "q";
    if (category == 2 && number == 2) return "u";
    if (category == 2 && number == 3) return "v";
    if (category == 3 && number == 4) return "z";
    if (category == 3 && number == 5) return "gh";
    if (category == 3 && number == 25 && type1 == 105) return "lnsp";
    return std::nullopt;
}

ConceptCache::Concepts evaluate_concepts(codes_handle* h, const std::string& file, long index) {
    std::optional<std::string> short_name = short_name_from_numbers(h);
    if (!short_name) short_name = detail::get_string(h, "shortName", file, index);
    return {*short_name, detail::get_string(h, "typeOfLevel", file, index),
            detail::get_string(h, "gridType", file, index)};
}

}  // namespace

ConceptCache::Concepts ConceptCache::get(codes_handle* h, const std::string& file, long index) {
    std::string id = concept_identity(h);
    if (id.empty()) return evaluate_concepts(h, file, index);
    {
        std::lock_guard lock(m_mutex);
        auto it = m_map.find(id);
        if (it != m_map.end()) return it->second;
    }
    Concepts c = evaluate_concepts(h, file, index);
    std::lock_guard lock(m_mutex);
    m_map.emplace(std::move(id), c);
    return c;
}

std::size_t ConceptCache::size() const {
    std::lock_guard lock(m_mutex);
    return m_map.size();
}

double read_step_h(codes_handle* h, const std::string& file, long index) {
    long units = 1;
    if (codes_get_long(h, "stepUnits", &units) != CODES_SUCCESS) units = 1;
    long step = 0;
    if (units == 1) {  // hours, the common case: no conversion
        check(codes_get_long(h, "endStep", &step), "cannot read the forecast step", file, index, "endStep");
        return static_cast<double>(step);
    }
    // Ask ecCodes for the step in minutes (stepUnits code 0), then seconds (13), so that any
    // coded unit (minutes, 3 h, 6 h, 12 h, days, seconds...) is converted by ecCodes itself.
    for (const auto& [code, per_hour] : std::array<std::pair<long, double>, 2>{{{0, 60.0}, {13, 3600.0}}}) {
        if (codes_set_long(h, "stepUnits", code) != CODES_SUCCESS) continue;
        if (codes_get_long(h, "endStep", &step) == CODES_SUCCESS) return static_cast<double>(step) / per_hour;
    }
    check(codes_set_long(h, "stepUnits", 1), "cannot convert the forecast step to hours", file, index, "stepUnits");
    check(codes_get_long(h, "endStep", &step), "cannot read the forecast step", file, index, "endStep");
    return static_cast<double>(step);
}

namespace {

// The keys of a message read from its ecCodes handle as the decision asks for them, each recorded.
class HandleKeys {
public:
    HandleKeys(codes_handle* h, const std::string& file, long index, ConceptCache* cache, MessageKeys& read)
        : m_h(h), m_file(file), m_index(index), m_cache(cache), m_read(read) {}
    std::optional<ConceptCache::Concepts> concepts() {
        return m_read.concepts = m_cache ? m_cache->get(m_h, m_file, m_index) : evaluate_concepts(m_h, m_file, m_index);
    }
    std::optional<long> edition() { return m_read.edition = detail::get_long(m_h, "edition", m_file, m_index); }
    std::optional<double> isobaric_level_pa(bool in_hpa, long edition) {
        return m_read.isobaric_level_pa = bdisp::ingest::isobaric_level_pa(m_h, in_hpa, edition, m_file, m_index);
    }
    std::optional<long> hybrid_level() { return m_read.hybrid_level = detail::get_long(m_h, "level", m_file, m_index); }
    std::optional<bool> has_data_type() { return m_read.has_data_type = detail::has_key(m_h, "dataType"); }
    std::optional<std::string> data_type() {
        return m_read.data_type = detail::get_string(m_h, "dataType", m_file, m_index);
    }
    std::optional<double> step_h() { return m_read.step_h = read_step_h(m_h, m_file, m_index); }
    std::optional<long> number() {
        return m_read.number = detail::has_key(m_h, "number") ? detail::get_long(m_h, "number", m_file, m_index) : 0;
    }
    std::optional<long> data_date() { return m_read.data_date = detail::get_long(m_h, "dataDate", m_file, m_index); }
    std::optional<long> data_time() { return m_read.data_time = detail::get_long(m_h, "dataTime", m_file, m_index); }
    bool exact_type_of_level() const { return true; }

private:
    codes_handle* m_h;
    const std::string& m_file;
    long m_index;
    ConceptCache* m_cache;
    MessageKeys& m_read;
};

// The keys of another message of the kind: what was recorded, nothing more, with the level of
// this message (when the kind leaves it out) as ecCodes reads it: GRIB2 level = scaled value with
// scale factor 0 on model levels, pressure = scaled value x 10^-factor Pa (isobaric_level_pa);
// GRIB1 level = octets 11-12, in hPa on isobaricInhPa.
class RecordedKeys {
public:
    RecordedKeys(const MessageKeys& k, const CodedLevel& level) : m_k(k), m_level(level) {}
    std::optional<ConceptCache::Concepts> concepts() const { return m_k.concepts; }
    std::optional<long> edition() const { return m_k.edition; }
    std::optional<double> isobaric_level_pa(bool in_hpa, long /*edition*/) const {
        if (!m_k.isobaric_level_pa || !m_level.masked) return m_k.isobaric_level_pa;
        if (m_level.edition == 1) {
            const auto level = static_cast<double>(m_level.scaled_value);
            return in_hpa ? level * 100.0 : level;
        }
        return static_cast<double>(m_level.scaled_value) * std::pow(10.0, -static_cast<double>(m_level.scale_factor));
    }
    std::optional<long> hybrid_level() const {
        if (!m_k.hybrid_level || !m_level.masked) return m_k.hybrid_level;
        if (m_level.edition == 2 && m_level.scale_factor != 0) return std::nullopt;
        return static_cast<long>(m_level.scaled_value);
    }
    std::optional<bool> has_data_type() const { return m_k.has_data_type; }
    std::optional<std::string> data_type() const { return m_k.data_type; }
    std::optional<double> step_h() const { return m_k.step_h; }
    std::optional<long> number() const { return m_k.number; }
    std::optional<long> data_date() const { return m_k.data_date; }
    std::optional<long> data_time() const { return m_k.data_time; }
    bool exact_type_of_level() const { return m_k.exact_type_of_level; }

private:
    const MessageKeys& m_k;
    const CodedLevel& m_level;
};

// The decision of classify_message on keys from `k`; nullopt when `k` lacks a key it needs.
template <class Keys>
std::optional<Classification> classify_with(Keys& k, const SelectOptions& options, const std::string& file,
                                            long index) {
    Classification out;
    auto skip = [&out](std::string reason) {
        out.skip_reason = std::move(reason);
        return out;
    };
    const std::optional<ConceptCache::Concepts> concepts = k.concepts();
    if (!concepts) return std::nullopt;
    const std::string& short_name = concepts->short_name;
    if (!one_of(short_name, {"u", "v", "t", "z", "gh", "q", "lnsp"})) return skip("shortName " + short_name);
    const std::string& tol = concepts->type_of_level;

    MessageSlot slot;
    slot.variable = short_name;
    const std::optional<long> edition = k.edition();
    if (!edition) return std::nullopt;
    if (tol == "isobaricInhPa" || tol == "isobaricInPa") {
        if (!one_of(short_name, {"u", "v", "t", "z", "gh"})) {
            if (!k.exact_type_of_level()) return std::nullopt;
            return skip(short_name + " on " + tol);
        }
        slot.level_type = LevelType::isobaric;
        const std::optional<double> level_pa = k.isobaric_level_pa(tol == "isobaricInhPa", *edition);
        if (!level_pa) return std::nullopt;
        slot.level = *level_pa;
        if (!(slot.level > 0.0)) return skip("isobaric level of 0 Pa");
    } else if (tol == "hybrid") {
        const std::optional<long> level = k.hybrid_level();
        if (!level) return std::nullopt;
        if (one_of(short_name, {"t", "u", "v", "q"})) {
            slot.level_type = LevelType::hybrid;
            slot.level = static_cast<double>(*level);
        } else if (one_of(short_name, {"lnsp", "z"}) && *level == 1) {
            // IFS archives the surface fields of a model-level run (ln of surface pressure and the
            // orography's geopotential) on model level 1.
            slot.level_type = LevelType::surface;
            slot.level = 0.0;
        } else {
            return skip(short_name + " on hybrid level " + std::to_string(*level));
        }
    } else if (tol == "surface") {
        if (!one_of(short_name, {"z", "lnsp"})) return skip(short_name + " on surface");
        slot.level_type = LevelType::surface;
        slot.level = 0.0;
    } else {
        return skip("typeOfLevel " + tol);
    }

    slot.grid_type = concepts->grid_type;
    if (slot.grid_type == "sh")
        throw DataError(file + ", message " + std::to_string(index) + ": " + short_name +
                        " is in spherical harmonics (gridType sh), which bdisp does not transform; "
                        "retrieve the fields on a grid instead (MARS/ecCodes: grid=0.25/0.25)");

    const std::optional<bool> has_data_type = k.has_data_type();
    if (!has_data_type) return std::nullopt;
    if (!*has_data_type) return skip("no dataType key");
    const std::optional<std::string> data_type = k.data_type();
    const std::optional<double> step = k.step_h();
    std::optional<long> number = k.number();
    if (!data_type || !step || !number) return std::nullopt;
    const double step_h = *step;
    if (*data_type == "an") {
        // Analyses keep `number` too: an ensemble of data assimilations (ERA5 enda) has members.
        if (step_h != 0.0) return skip("analysis with non-zero step");
        slot.key.kind = ProfileKind::analysis;
    } else if (*data_type == "fc" || *data_type == "cf" || *data_type == "pf") {
        slot.key.kind = ProfileKind::forecast;
        if (*data_type == "cf") number = 0;
        if (options.analysis_from_step0 && step_h == 0.0 && *data_type != "pf") slot.key.kind = ProfileKind::analysis;
    } else {
        return skip("dataType " + *data_type);
    }
    slot.key.ensemble_number = *number;
    slot.key.step_h = slot.key.kind == ProfileKind::analysis ? 0.0 : step_h;
    const std::optional<long> date = k.data_date();
    const std::optional<long> time = k.data_time();
    if (!date || !time) return std::nullopt;
    try {
        slot.key.base_time = from_grib_date_time(*date, *time);
    } catch (const DataError& e) {
        throw DataError(file + ", message " + std::to_string(index) + ": bad dataDate/dataTime: " + e.what());
    }
    out.slot = std::move(slot);
    return out;
}

}  // namespace

namespace {

std::uint32_t be(const unsigned char* p, unsigned n) {
    std::uint32_t v = 0;
    for (unsigned i = 0; i < n; ++i) v = (v << 8) | p[i];
    return v;
}

std::optional<MessageKind> grib2_kind(const std::vector<unsigned char>& b) {
    MessageKind k;
    k.level.edition = 2;
    k.key.push_back('2');
    k.key.push_back(static_cast<char>(b[6]));  // discipline
    std::size_t at = 16;
    for (;;) {
        if (at + 5 > b.size()) return std::nullopt;
        const std::uint32_t len = be(&b[at], 4);
        const unsigned number = b[at + 4];
        if (number >= 5 && number <= 8) break;  // the data sections: nothing the keys read
        if (len < 5 || at + len > b.size() || number < 1) return std::nullopt;
        std::string section(reinterpret_cast<const char*>(&b[at]), len);
        const std::optional<CodedLevel> level = number == 4 ? grib2_kind_level(&b[at], len) : std::nullopt;
        if (level) {
            k.level = *level;
            section.replace(24, 4, 4, '\0');  // octets 25-28, the scaled value
        }
        k.key += section;
        at += len;
    }
    return k;
}

std::optional<MessageKind> grib1_kind(const std::vector<unsigned char>& b) {
    MessageKind k;
    k.level.edition = 1;
    k.key.push_back('1');
    std::size_t at = 8;
    if (at + 28 > b.size()) return std::nullopt;
    const std::uint32_t pds_len = be(&b[at], 3);
    if (pds_len < 28 || at + pds_len > b.size()) return std::nullopt;
    std::string pds(reinterpret_cast<const char*>(&b[at]), pds_len);
    if (const std::optional<CodedLevel> level = grib1_kind_level(&b[at], pds_len)) {
        k.level = *level;
        pds.replace(10, 2, 2, '\0');  // octets 11-12, the level
    }
    pds.replace(26, 2, 2, '\0');  // octets 27-28: the decimal scale factor of the values
    k.key += pds;
    const unsigned flags = b[at + 7];
    at += pds_len;
    if ((flags & 0x80U) != 0) {  // a GDS
        if (at + 3 > b.size()) return std::nullopt;
        const std::uint32_t len = be(&b[at], 3);
        if (len < 3 || at + len > b.size()) return std::nullopt;
        k.key.append(reinterpret_cast<const char*>(&b[at]), len);
        at += len;
    }
    if ((flags & 0x40U) != 0) {  // a BMS: its flags only (octets 5-6, the table reference)
        if (at + 6 > b.size()) return std::nullopt;
        const std::uint32_t len = be(&b[at], 3);
        if (len < 6 || at + len > b.size()) return std::nullopt;
        k.key.append(reinterpret_cast<const char*>(&b[at + 4]), 2);
        at += len;
    }
    if (at + 4 > b.size()) return std::nullopt;
    k.key.push_back(static_cast<char>(b[at + 3]));  // BDS octet 4: the packing flags
    return k;
}

}  // namespace

std::optional<MessageKind> message_kind(const std::vector<unsigned char>& bytes) {
    if (bytes.size() < 16 || bytes[0] != 'G' || bytes[1] != 'R' || bytes[2] != 'I' || bytes[3] != 'B')
        return std::nullopt;
    if (bytes[7] == 2) return grib2_kind(bytes);
    if (bytes[7] == 1) return grib1_kind(bytes);
    return std::nullopt;
}

Classification classify_message(codes_handle* h, const SelectOptions& options, const std::string& file, long index,
                                ConceptCache* cache, MessageKeys* read) {
    MessageKeys keys;
    if (read) *read = MessageKeys{};
    HandleKeys source(h, file, index, cache, read ? *read : keys);
    // Every key comes from the handle, so there is always a decision.
    return *classify_with(source, options, file, index);
}

std::optional<Classification> classify_keys(const MessageKeys& keys, const CodedLevel& level,
                                            const SelectOptions& options, const std::string& file, long index) {
    RecordedKeys source(keys, level);
    return classify_with(source, options, file, index);
}

std::optional<MessageKeys> TemplateCache::find(const HeaderTemplate& t) const {
    std::optional<MessageKeys> k;
    {
        std::lock_guard lock(m_mutex);
        auto it = m_map.find(t.key);
        if (it == m_map.end()) return std::nullopt;
        k = it->second;
    }
    if (k->step_h) k->step_h = t.step_h;
    if (k->data_date) k->data_date = t.data_date;
    if (k->data_time) k->data_time = t.data_time;
    return k;
}

void TemplateCache::learn(const HeaderTemplate& t, const MessageKeys& keys) {
    auto agrees = [](const auto& read, const auto& decoded) { return !read || *read == decoded; };
    if (keys.hybrid_level || !agrees(keys.step_h, t.step_h) || !agrees(keys.data_date, t.data_date) ||
        !agrees(keys.data_time, t.data_time))
        return;
    MessageKeys kept = keys;
    // A GRIB2 pressure level left out of the kind may be isobaricInhPa or isobaricInPa by its value:
    // a decision that names the type of level (a skip reason) asks ecCodes (classify_keys: nullopt).
    if (t.level.masked && t.level.edition == 2) kept.exact_type_of_level = false;
    std::lock_guard lock(m_mutex);
    m_map.emplace(t.key, std::move(kept));
}

std::size_t TemplateCache::size() const {
    std::lock_guard lock(m_mutex);
    return m_map.size();
}

}  // namespace bdisp::ingest
