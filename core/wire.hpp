#pragma once
// The byte encoding of what bdisp sends between its own processes: requests and results of the
// decoding worker processes (ingest/isolated_decoder.hpp) and the decoded files the ranks of an MPI
// ingest send to rank 0 (pipeline/ingest_run.hpp): values in host order (every end is the same
// binary on the same architecture), strings and arrays with a 64-bit length first. Not a file
// format: nothing is stored so.

#include "core/field_value.hpp"

#include <cstdint>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace bdisp::wire {

class Writer {
public:
    void u8(unsigned v) { m_b.push_back(static_cast<char>(v)); }
    template <class T>
    void raw(const T& v) {
        static_assert(std::is_trivially_copyable_v<T>);
        const char* p = reinterpret_cast<const char*>(&v);
        m_b.append(p, sizeof v);
    }
    void str(const std::string& s) {
        raw<std::uint64_t>(s.size());
        m_b += s;
    }
    void doubles(const std::vector<double>& v) { array(v); }
    template <class T>
    void array(const std::vector<T>& v) {
        static_assert(std::is_trivially_copyable_v<T>);
        raw<std::uint64_t>(v.size());
        if (!v.empty()) m_b.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
    }
    const std::string& bytes() const noexcept { return m_b; }
    std::string take() noexcept { return std::move(m_b); }

private:
    std::string m_b;
};

/// Reads what a Writer wrote; throws std::runtime_error past the end (a short or corrupt frame).
class Reader {
public:
    explicit Reader(const std::string& b) : m_b(b) {}
    unsigned u8() { return static_cast<unsigned char>(take(1)[0]); }
    template <class T>
    T raw() {
        static_assert(std::is_trivially_copyable_v<T>);
        T v;
        std::memcpy(&v, take(sizeof v), sizeof v);
        return v;
    }
    std::string str() {
        const auto n = raw<std::uint64_t>();
        return std::string(take(n), n);
    }
    std::vector<double> doubles() { return array<double>(); }
    template <class T>
    std::vector<T> array() {
        static_assert(std::is_trivially_copyable_v<T>);
        const auto n = raw<std::uint64_t>();
        if (n > (m_b.size() - m_pos) / sizeof(T)) throw std::runtime_error("bdisp: short frame between processes");
        std::vector<T> v(n);
        if (n > 0) std::memcpy(v.data(), take(n * sizeof(T)), n * sizeof(T));
        return v;
    }

private:
    const char* take(std::uint64_t n) {
        if (n > m_b.size() - m_pos) throw std::runtime_error("bdisp: short frame between processes");
        const char* p = m_b.data() + m_pos;
        m_pos += n;
        return p;
    }
    const std::string& m_b;
    std::size_t m_pos = 0;
};

/// A list of field values; the PV arrays the values share are sent once each.
inline void put_field_values(Writer& o, const std::vector<FieldValue>& values) {
    std::vector<const std::vector<double>*> pvs;
    o.raw<std::uint64_t>(values.size());
    for (const auto& v : values) {
        o.raw<int>(static_cast<int>(v.key.kind));
        o.raw(v.key.base_time);
        o.raw(v.key.step_h);
        o.raw(v.key.ensemble_number);
        o.raw<int>(static_cast<int>(v.level_type));
        o.raw(v.level);
        o.str(v.variable);
        o.raw(v.value);
        o.raw(v.message_index);
        o.str(v.file);
        long pv_index = -1;
        if (v.pv) {
            for (std::size_t k = 0; k < pvs.size(); ++k)
                if (pvs[k] == v.pv.get()) pv_index = static_cast<long>(k);
            if (pv_index < 0) {
                pvs.push_back(v.pv.get());
                o.raw<long>(-2);  // a new PV array follows
                o.doubles(*v.pv);
                continue;
            }
        }
        o.raw<long>(pv_index);
    }
}

/// What put_field_values wrote.
inline std::vector<FieldValue> get_field_values(Reader& in) {
    std::vector<FieldValue> values;
    std::vector<std::shared_ptr<const std::vector<double>>> pvs;
    const auto n_values = in.raw<std::uint64_t>();
    for (std::uint64_t i = 0; i < n_values; ++i) {
        FieldValue v;
        v.key.kind = static_cast<ProfileKind>(in.raw<int>());
        v.key.base_time = in.raw<decltype(v.key.base_time)>();
        v.key.step_h = in.raw<double>();
        v.key.ensemble_number = in.raw<long>();
        v.level_type = static_cast<LevelType>(in.raw<int>());
        v.level = in.raw<double>();
        v.variable = in.str();
        v.value = in.raw<double>();
        v.message_index = in.raw<long>();
        v.file = in.str();
        const long pv = in.raw<long>();
        if (pv == -2) {
            pvs.push_back(std::make_shared<const std::vector<double>>(in.doubles()));
            v.pv = pvs.back();
        } else if (pv >= 0 && static_cast<std::size_t>(pv) < pvs.size()) {
            v.pv = pvs[static_cast<std::size_t>(pv)];
        }
        values.push_back(std::move(v));
    }
    return values;
}

}  // namespace bdisp::wire
