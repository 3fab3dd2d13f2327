#pragma once
// XXH64 (Yann Collet's xxHash, 64-bit, seed 0), written out here from its specification: the
// content hash of the catalog's sources (db/content_hash.hpp) and of the bytes a GRIB reader read
// (ingest::GribFile::content_hash). Why XXH64 and not SHA-256: the hash only has to tell "same
// bytes" from "changed bytes" for files the user owns (no adversary), and XXH64 runs at memory
// speed (several GB/s) where SHA-256 in plain C++ manages ~300 MB/s.

#include <cstddef>
#include <cstdint>
#include <span>

namespace bdisp {

/// Streaming XXH64 (seed 0): update() with the bytes in any chunking, then digest().
class Xxh64 {
public:
    Xxh64() noexcept;
    void update(std::span<const std::byte> data) noexcept;
    std::uint64_t digest() const noexcept;

private:
    std::uint64_t m_v[4];
    std::uint64_t m_total = 0;
    std::byte m_buf[32];
    std::size_t m_buf_n = 0;
};

/// XXH64 of a byte string.
std::uint64_t xxh64(std::span<const std::byte> data) noexcept;

}  // namespace bdisp
