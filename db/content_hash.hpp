#pragma once
// The content hash of an ingested file: XXH64 (Yann Collet's xxHash, 64-bit, seed 0,
// core/xxh64.hpp). Why XXH64 and not SHA-256: the hash only has to tell "same
// bytes" from "changed bytes" for files the user owns (no adversary), and XXH64 runs at memory
// speed (several GB/s) where SHA-256 in plain C++ manages ~300 MB/s; on a multi-GB archive that is
// the difference between a re-run that takes seconds and one that takes minutes. The 64-bit
// collision odds (~n^2/2^65: 1e-10 for 100 000 files) are negligible. Stored as 16 hex digits.

#include "core/xxh64.hpp"

#include <cstdint>
#include <filesystem>
#include <string>

namespace bdisp::db {

using bdisp::Xxh64;
using bdisp::xxh64;

/// XXH64 of a file's content as 16 lower-case hex digits. Throws DataError naming the file when it
/// cannot be read.
std::string file_content_hash(const std::filesystem::path& path);

/// The quick identity of a file, "q" and 16 hex digits: XXH64 of its size, its modification time
/// (nanoseconds) and its bytes when it has at most quick_hash_whole_bytes, else of its first and
/// last 64 KiB and of 16 blocks of 4 KiB spread evenly between (docs/catalog.md, "Unchanged
/// files"). It reads at most 192 KiB of a file of any size. Throws DataError naming the file
/// when it cannot be read.
std::string file_quick_hash(const std::filesystem::path& path, std::int64_t size_bytes, std::int64_t mtime_ns);

/// A file's quick identity and, when that read the file whole (at most quick_hash_whole_bytes), its
/// content hash from the same bytes (file_content_hash's, at no further read); else content_hash
/// is empty.
struct FileIdentity {
    std::string quick_hash;
    std::string content_hash;
};
FileIdentity file_identity(const std::filesystem::path& path, std::int64_t size_bytes, std::int64_t mtime_ns);

/// Files up to this size are read whole by file_quick_hash.
inline constexpr std::int64_t quick_hash_whole_bytes = std::int64_t{1} << 20;

}  // namespace bdisp::db
