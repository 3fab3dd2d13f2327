#pragma once
// The byte encoding of the requests and results that bdisp sends to and from its decoding worker
// processes (ingest/isolated_decoder.hpp): values in host order (both ends are the same binary),
// strings and arrays with a 64-bit length first. Not a file format: nothing is stored so.

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace bdisp::ingest::wire {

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
    void doubles(const std::vector<double>& v) {
        raw<std::uint64_t>(v.size());
        if (!v.empty()) m_b.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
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
    std::vector<double> doubles() {
        const auto n = raw<std::uint64_t>();
        if (n > (m_b.size() - m_pos) / sizeof(double)) throw std::runtime_error("decode worker: short frame");
        std::vector<double> v(n);
        if (n > 0) std::memcpy(v.data(), take(n * sizeof(double)), n * sizeof(double));
        return v;
    }

private:
    const char* take(std::uint64_t n) {
        if (n > m_b.size() - m_pos) throw std::runtime_error("decode worker: short frame");
        const char* p = m_b.data() + m_pos;
        m_pos += n;
        return p;
    }
    const std::string& m_b;
    std::size_t m_pos = 0;
};

}  // namespace bdisp::ingest::wire
