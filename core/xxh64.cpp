#include "core/xxh64.hpp"

#include <cstring>

namespace bdisp {
namespace {

constexpr std::uint64_t p1 = 0x9E3779B185EBCA87ULL;
constexpr std::uint64_t p2 = 0xC2B2AE3D27D4EB4FULL;
constexpr std::uint64_t p3 = 0x165667B19E3779F9ULL;
constexpr std::uint64_t p4 = 0x85EBCA77C2B2AE63ULL;
constexpr std::uint64_t p5 = 0x27D4EB2F165667C5ULL;

constexpr std::uint64_t rotl(std::uint64_t x, int r) noexcept { return (x << r) | (x >> (64 - r)); }

// Little-endian reads, as the specification defines them (memcpy: no alignment assumptions;
// this machine and every target of bdisp is little-endian).
std::uint64_t read64(const std::byte* p) noexcept {
    std::uint64_t v;
    std::memcpy(&v, p, 8);
    return v;
}
std::uint32_t read32(const std::byte* p) noexcept {
    std::uint32_t v;
    std::memcpy(&v, p, 4);
    return v;
}

constexpr std::uint64_t round(std::uint64_t acc, std::uint64_t input) noexcept {
    acc += input * p2;
    acc = rotl(acc, 31);
    return acc * p1;
}
constexpr std::uint64_t merge_round(std::uint64_t acc, std::uint64_t val) noexcept {
    acc ^= round(0, val);
    return acc * p1 + p4;
}

}  // namespace

Xxh64::Xxh64() noexcept : m_v{p1 + p2, p2, 0, 0 - p1}, m_buf{} {}

void Xxh64::update(std::span<const std::byte> data) noexcept {
    const std::byte* p = data.data();
    std::size_t n = data.size();
    m_total += n;
    if (m_buf_n + n < 32) {
        if (n > 0) std::memcpy(m_buf + m_buf_n, p, n);
        m_buf_n += n;
        return;
    }
    if (m_buf_n > 0) {
        const std::size_t fill = 32 - m_buf_n;
        std::memcpy(m_buf + m_buf_n, p, fill);
        for (int i = 0; i < 4; ++i) m_v[i] = round(m_v[i], read64(m_buf + 8 * i));
        p += fill;
        n -= fill;
        m_buf_n = 0;
    }
    while (n >= 32) {
        for (int i = 0; i < 4; ++i) m_v[i] = round(m_v[i], read64(p + 8 * i));
        p += 32;
        n -= 32;
    }
    if (n > 0) std::memcpy(m_buf, p, n);
    m_buf_n = n;
}

std::uint64_t Xxh64::digest() const noexcept {
    std::uint64_t h;
    if (m_total >= 32) {
        h = rotl(m_v[0], 1) + rotl(m_v[1], 7) + rotl(m_v[2], 12) + rotl(m_v[3], 18);
        for (int i = 0; i < 4; ++i) h = merge_round(h, m_v[i]);
    } else {
        h = m_v[2] + p5;  // m_v[2] is the seed (0) when no stripe was consumed
    }
    h += m_total;
    const std::byte* p = m_buf;
    std::size_t n = m_buf_n;
    while (n >= 8) {
        h ^= round(0, read64(p));
        h = rotl(h, 27) * p1 + p4;
        p += 8;
        n -= 8;
    }
    if (n >= 4) {
        h ^= static_cast<std::uint64_t>(read32(p)) * p1;
        h = rotl(h, 23) * p2 + p3;
        p += 4;
        n -= 4;
    }
    while (n > 0) {
        h ^= static_cast<std::uint64_t>(std::to_integer<unsigned>(*p)) * p5;
        h = rotl(h, 11) * p1;
        ++p;
        --n;
    }
    h ^= h >> 33;
    h *= p2;
    h ^= h >> 29;
    h *= p3;
    h ^= h >> 32;
    return h;
}

std::uint64_t xxh64(std::span<const std::byte> data) noexcept {
    Xxh64 h;
    h.update(data);
    return h.digest();
}

}  // namespace bdisp
