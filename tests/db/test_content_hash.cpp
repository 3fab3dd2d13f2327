// XXH64 against the reference implementation: the digests below were computed with libxxhash
// 0.8.1 (Debian's libxxhash0, XXH64(data, len, seed 0)), not with this code.

#include "core/error.hpp"
#include "db/content_hash.hpp"
#include "tests/db/temp_dir.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

using bdisp::db::Xxh64;
using bdisp::db::xxh64;

namespace {
std::span<const std::byte> bytes(const std::string& s) {
    return std::as_bytes(std::span<const char>(s.data(), s.size()));
}

std::string pattern_10496() {  // bytes 0..255 repeated 41 times
    std::string s;
    for (int r = 0; r < 41; ++r)
        for (int i = 0; i < 256; ++i) s.push_back(static_cast<char>(i));
    return s;
}
}  // namespace

TEST(Xxh64, MatchesTheReferenceImplementationOnShortInputs) {
    EXPECT_EQ(xxh64(bytes("")), 0xef46db3751d8e999ULL);
    EXPECT_EQ(xxh64(bytes("a")), 0xd24ec4f1a98c6e5bULL);
    EXPECT_EQ(xxh64(bytes("abc")), 0x44bc2cf5ad770999ULL);
    EXPECT_EQ(xxh64(bytes("The quick brown fox jumps over the lazy dog")), 0x0b242d361fda71bcULL);
}

TEST(Xxh64, MatchesTheReferenceImplementationOnALongInputInAnyChunking) {
    const std::string s = pattern_10496();
    EXPECT_EQ(xxh64(bytes(s)), 0x02eabcb0bce4891aULL);
    for (std::size_t chunk : {1u, 7u, 31u, 32u, 33u, 1000u}) {
        Xxh64 h;
        for (std::size_t i = 0; i < s.size(); i += chunk) h.update(bytes(s.substr(i, chunk)));
        EXPECT_EQ(h.digest(), 0x02eabcb0bce4891aULL) << "chunk " << chunk;
    }
}

TEST(Xxh64, FileHashIsSixteenHexDigitsOfTheContent) {
    bdisp::test::TempDir dir;
    {
        std::ofstream f(dir / "f.bin", std::ios::binary);
        f << pattern_10496();
    }
    EXPECT_EQ(bdisp::db::file_content_hash(dir / "f.bin"), "02eabcb0bce4891a");
    EXPECT_THROW(bdisp::db::file_content_hash(dir / "absent.bin"), bdisp::DataError);
}

// A file the quick identity reads whole (at most 1 MiB) has its content hash from those bytes, the
// reference digest of its content; a larger one has none (a decoder that reads it whole gives it,
// docs/catalog.md "Unchanged files"). The quick identity is file_quick_hash's either way.
TEST(Xxh64, TheIdentityOfAFileReadWholeCarriesItsContentHash) {
    bdisp::test::TempDir dir;
    std::ofstream(dir / "small.bin", std::ios::binary) << pattern_10496();
    const auto small = bdisp::db::file_identity(dir / "small.bin", 10496, 123);
    EXPECT_EQ(small.content_hash, "02eabcb0bce4891a");
    EXPECT_EQ(small.quick_hash, bdisp::db::file_quick_hash(dir / "small.bin", 10496, 123));
    const std::int64_t big_size = bdisp::db::quick_hash_whole_bytes + 1;
    std::ofstream(dir / "big.bin", std::ios::binary) << std::string(static_cast<std::size_t>(big_size), 'x');
    const auto big = bdisp::db::file_identity(dir / "big.bin", big_size, 123);
    EXPECT_EQ(big.content_hash, "");
    EXPECT_EQ(big.quick_hash, bdisp::db::file_quick_hash(dir / "big.bin", big_size, 123));
    EXPECT_EQ(big.quick_hash.size(), 17u);
}
