#include "db/value_sets.hpp"

#include "core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <tuple>

namespace bdisp::db {

std::string detail::describe_key(const ProfileKey& k) {
    std::string s = fmt::format("{} {} +{} h", to_string(k.kind), format_iso8601(k.base_time), k.step_h);
    if (k.ensemble_number != 0) s += fmt::format(" member {}", k.ensemble_number);
    return s;
}

std::string detail::describe_field(LevelType lt, double level, const std::string& variable) {
    switch (lt) {
        case LevelType::isobaric:
            return fmt::format("{} at {} Pa", variable, level);
        case LevelType::hybrid:
            return fmt::format("{} at model level {}", variable, level);
        case LevelType::surface:
            return fmt::format("{} at the surface", variable);
    }
    return variable;
}

namespace {

bool values_agree(double a, double b) {
    return std::fabs(a - b) <= value_tolerance_frac * std::max({std::fabs(a), std::fabs(b), 1.0});
}

bool plain_name(std::string_view s) {
    return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
    });
}

// Reads the value_list text from its start; every error names the column's owner.
class ListReader {
public:
    ListReader(std::string_view text, const std::string& what) : m_text(text), m_what(what) {}

    bool at(char c) {
        skip_space();
        return m_pos < m_text.size() && m_text[m_pos] == c;
    }
    void expect(char c) {
        if (!at(c)) fail(fmt::format("'{}' expected", c));
        ++m_pos;
    }
    std::string_view string() {
        expect('"');
        const std::size_t end = m_text.find('"', m_pos);
        if (end == std::string_view::npos) fail("an unterminated string");
        const std::string_view s = m_text.substr(m_pos, end - m_pos);
        if (!plain_name(s)) fail("a string that is not a plain name");
        m_pos = end + 1;
        return s;
    }
    double number() {
        skip_space();
        double x = 0.0;
        const char* first = m_text.data() + m_pos;
        const auto [ptr, ec] = std::from_chars(first, m_text.data() + m_text.size(), x);
        if (ec != std::errc() || !std::isfinite(x)) fail("a number expected");
        m_pos += static_cast<std::size_t>(ptr - first);
        return x;
    }
    std::int64_t integer() {
        skip_space();
        std::int64_t x = 0;
        const char* first = m_text.data() + m_pos;
        const auto [ptr, ec] = std::from_chars(first, m_text.data() + m_text.size(), x);
        if (ec != std::errc()) fail("an integer expected");
        m_pos += static_cast<std::size_t>(ptr - first);
        return x;
    }
    bool null() {
        skip_space();
        if (m_text.substr(m_pos, 4) != "null") return false;
        m_pos += 4;
        return true;
    }
    void end() {
        skip_space();
        if (m_pos != m_text.size()) fail("text after the list");
    }
    [[noreturn]] void fail(const std::string& why) const {
        throw DataError(fmt::format("the catalog's values of {} are not a value list ({} at character {})", m_what, why,
                                    m_pos + 1));
    }

private:
    void skip_space() {
        while (m_pos < m_text.size() &&
               (m_text[m_pos] == ' ' || m_text[m_pos] == '\n' || m_text[m_pos] == '\t' || m_text[m_pos] == '\r'))
            ++m_pos;
    }
    std::string_view m_text;
    const std::string& m_what;
    std::size_t m_pos = 0;
};

}  // namespace

std::vector<FieldValue> canonical_values(const ProfileKey& key, std::vector<FieldValue> values) {
    // The order SQL's ORDER BY level_type, level, variable, path, message_index gave before schema
    // v6: level types by their text, strings by their bytes.
    std::stable_sort(values.begin(), values.end(), [](const FieldValue& a, const FieldValue& b) {
        const std::string_view ta = to_string(a.level_type), tb = to_string(b.level_type);
        return std::tie(ta, a.level, a.variable, a.file, a.message_index) <
               std::tie(tb, b.level, b.variable, b.file, b.message_index);
    });
    std::vector<FieldValue> out;
    out.reserve(values.size());
    for (FieldValue& fv : values) {
        if (!out.empty()) {
            const FieldValue& first = out.back();
            if (first.level_type == fv.level_type && first.level == fv.level && first.variable == fv.variable) {
                if (!values_agree(first.value, fv.value))
                    throw DataError(fmt::format(
                        "two messages disagree on {} of {}: {} in {} message {}, {} in {} message {}",
                        detail::describe_field(fv.level_type, fv.level, fv.variable), detail::describe_key(key),
                        first.value, first.file, first.message_index, fv.value, fv.file, fv.message_index));
                continue;
            }
        }
        out.push_back(std::move(fv));
    }
    return out;
}

std::string encode_value_list(const std::vector<FieldValue>& values, const std::vector<std::int64_t>& pv_ids) {
    std::string out;
    out.reserve(values.size() * 48 + 2);
    out += '[';
    for (std::size_t i = 0; i < values.size(); ++i) {
        const FieldValue& fv = values[i];
        if (!plain_name(fv.variable))
            throw DataError(fmt::format("the variable name '{}' of message {} of {} is not a plain name", fv.variable,
                                        fv.message_index, fv.file));
        if (i > 0) out += ',';
        // {} of a double is its shortest text that reads back to the same bits.
        fmt::format_to(std::back_inserter(out), "[\"{}\",{},\"{}\",{},{},", to_string(fv.level_type), fv.level,
                       fv.variable, fv.value, fv.message_index);
        const std::int64_t pv = pv_ids.empty() ? 0 : pv_ids[i];
        if (pv == 0)
            out += "null]";
        else
            fmt::format_to(std::back_inserter(out), "{}]", pv);
    }
    out += ']';
    return out;
}

std::vector<StoredValue> decode_value_list(std::string_view text, const std::string& what) {
    ListReader in(text, what);
    std::vector<StoredValue> out;
    in.expect('[');
    if (in.at(']')) {
        in.expect(']');
        in.end();
        return out;
    }
    for (;;) {
        StoredValue v;
        in.expect('[');
        const std::string_view lt = in.string();
        const auto type = parse_level_type(lt);
        if (!type) in.fail(fmt::format("the unknown level type '{}'", lt));
        v.level_type = *type;
        in.expect(',');
        v.level = in.number();
        in.expect(',');
        v.variable = std::string(in.string());
        in.expect(',');
        v.value = in.number();
        in.expect(',');
        v.message_index = static_cast<long>(in.integer());
        in.expect(',');
        v.pv_id = in.null() ? 0 : in.integer();
        in.expect(']');
        out.push_back(std::move(v));
        if (in.at(']')) break;
        in.expect(',');
    }
    in.expect(']');
    in.end();
    return out;
}

std::vector<KeyValueSet> prepare_value_sets(const std::string& path, const DecodedFile& decoded,
                                            const ProfileAssembler* assemble) {
    std::map<ProfileKey, std::vector<FieldValue>> by_key;
    for (const FieldValue& fv : decoded.values) {
        FieldValue v = fv;
        v.file = path;
        by_key[fv.key].push_back(std::move(v));
    }
    std::vector<KeyValueSet> out;
    out.reserve(by_key.size());
    for (auto& [key, values] : by_key) {
        KeyValueSet set;
        set.key = key;
        const bool any_pv = std::any_of(values.begin(), values.end(), [](const FieldValue& v) { return v.pv; });
        const bool all_finite =
            std::all_of(values.begin(), values.end(), [](const FieldValue& v) { return std::isfinite(v.value); });
        try {
            if (!any_pv && all_finite) set.value_list = encode_value_list(values);
            if (assemble && all_finite) set.alone = (*assemble)(key, canonical_values(key, values));
        } catch (const std::exception&) {
            // The writer meets the same error on these values and fails the file with it.
            set.value_list.clear();
            set.alone.reset();
        }
        set.values = std::move(values);
        out.push_back(std::move(set));
    }
    return out;
}

}  // namespace bdisp::db
