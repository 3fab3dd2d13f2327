// The byte floor (docs/ingest.md): a field of simple packing without a bitmap is read up to its packed
// values only, and then the bits of the values asked for (GribFile headers_only). Truth: ecCodes'
// decode of the whole message (codes_get_double_array), to the bit, on synth archives of both
// editions on regular and reduced grids, and on every real file of ../shared/realdata.

#include "core/datetime.hpp"
#include "core/error.hpp"
#include "core/xxh64.hpp"
#include "ingest/grib_decoder.hpp"
#include "ingest/grib_file.hpp"
#include "ingest/grib_writer.hpp"
#include "tests/ingest/fixtures.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>
#include <vector>

using namespace bdisp;
using namespace bdisp::ingest;
namespace fs = std::filesystem;

namespace {

struct Compared {
    long n_messages = 0;
    long n_headers_only = 0;
    long n_values = 0;
    std::uint64_t header_bytes = 0;   // bytes the headers-only messages hold
    std::uint64_t message_bytes = 0;  // bytes of the same messages whole
};

std::string key_text(codes_handle* h, const char* key) {
    char buf[256];
    size_t len = sizeof buf;
    const int rc = codes_get_string(h, key, buf, &len);
    return rc == CODES_SUCCESS ? std::string(buf) : "(rc " + std::to_string(rc) + ")";
}

// Reads `path` whole and headers only, message by message: the same messages and grid keys, the
// same header keys; a headers-only message's values at spread indices equal ecCodes' decode of the
// whole message to the bit.
Compared compare_readings(const fs::path& path) {
    Compared c;
    GribFile whole(path), heads(path, true);
    while (auto m = whole.next()) {
        auto h = heads.next();
        if (!h) {
            ADD_FAILURE() << path << ": the headers-only reading ends before message " << m->index;
            return c;
        }
        ++c.n_messages;
        EXPECT_EQ(h->grid_key, m->grid_key) << path << " message " << m->index;
        for (const char* key : {"shortName", "typeOfLevel", "level", "gridType", "dataDate", "dataTime", "endStep",
                                "dataType", "Ni", "Nj", "N", "numberOfDataPoints", "latitudeOfFirstGridPointInDegrees",
                                "longitudeOfLastGridPointInDegrees", "jScansPositively"})
            EXPECT_EQ(key_text(h->get(), key), key_text(m->get(), key))
                << path << " message " << m->index << " " << key;
        // The reference time read from the bytes is ecCodes' dataDate and dataTime, whole and headers only.
        long date = 0, time = 0;
        EXPECT_EQ(codes_get_long(m->get(), "dataDate", &date), CODES_SUCCESS);
        EXPECT_EQ(codes_get_long(m->get(), "dataTime", &time), CODES_SUCCESS);
        EXPECT_EQ(reference_time_s(m->bytes), from_grib_date_time(date, time)) << path << " message " << m->index;
        EXPECT_EQ(reference_time_s(h->bytes), from_grib_date_time(date, time)) << path << " message " << m->index;
        for (const char* array : {"pl", "pv"}) {
            size_t nh = 0, nm = 0;
            EXPECT_EQ(codes_get_size(h->get(), array, &nh), codes_get_size(m->get(), array, &nm));
            EXPECT_EQ(nh, nm) << path << " message " << m->index << " " << array;
        }
        EXPECT_EQ(h->simple.has_value(), m->simple.has_value()) << path << " message " << m->index;
        if (!h->headers_only) continue;
        ++c.n_headers_only;
        EXPECT_TRUE(h->simple);
        c.header_bytes += h->bytes.size();
        c.message_bytes += m->bytes.size();
        size_t size = 0;
        EXPECT_EQ(codes_get_size(m->get(), "values", &size), CODES_SUCCESS);
        std::vector<double> all(size);
        EXPECT_EQ(codes_get_double_array(m->get(), "values", all.data(), &size), CODES_SUCCESS);
        std::vector<int> index;
        for (std::size_t k = 0; k < 61 && size > 0; ++k) index.push_back(static_cast<int>(k * (size - 1) / 60));
        std::vector<double> ours(index.size()), from_whole(index.size());
        if (!heads.simple_values(*h, index.data(), index.size(), ours.data()) ||
            !whole.simple_values(*m, index.data(), index.size(), from_whole.data())) {
            ADD_FAILURE() << path << " message " << m->index << ": simple_values refused the indices";
            continue;
        }
        for (std::size_t k = 0; k < index.size(); ++k) {
            const double ecc = all[static_cast<std::size_t>(index[k])];
            EXPECT_EQ(ours[k], ecc) << path << " message " << m->index << " value " << index[k];
            EXPECT_EQ(from_whole[k], ecc) << path << " message " << m->index << " value " << index[k];
            ++c.n_values;
        }
        // Past the last value: refused, not read.
        const int beyond = static_cast<int>(size);
        double x = 0.0;
        EXPECT_FALSE(heads.simple_values(*h, &beyond, 1, &x));
    }
    EXPECT_FALSE(heads.next()) << path << ": the headers-only reading has more messages";
    return c;
}

Compared compare_folder(const fs::path& dir) {
    Compared all;
    std::vector<fs::path> files = grib_files_under(dir);
    for (const auto& f : files) {
        const Compared c = compare_readings(f);
        all.n_messages += c.n_messages;
        all.n_headers_only += c.n_headers_only;
        all.n_values += c.n_values;
        all.header_bytes += c.header_bytes;
        all.message_bytes += c.message_bytes;
    }
    return all;
}

// The site values of every file of `dir`, with and without the byte floor: the same, to the bit.
long compare_site_decodes(const fs::path& dir, double lat, double lon) {
    DecodeOptions whole;
    whole.headers_only = false;
    const SiteDecoder floor(lat, lon), plain(lat, lon, whole);
    long n = 0;
    for (const auto& f : grib_files_under(dir)) {
        FileDecodeResult a, b;
        std::string ea, eb;
        try {
            a = floor.decode_file(f);
        } catch (const Error& e) {
            ea = e.what();
        }
        try {
            b = plain.decode_file(f);
        } catch (const Error& e) {
            eb = e.what();
        }
        EXPECT_EQ(ea, eb) << f;
        EXPECT_EQ(a.n_messages, b.n_messages) << f;
        EXPECT_EQ(a.skip_reasons, b.skip_reasons) << f;
        EXPECT_EQ(a.notes, b.notes) << f;
        EXPECT_EQ(a.values.size(), b.values.size()) << f;
        for (std::size_t k = 0; k < a.values.size() && k < b.values.size(); ++k) {
            EXPECT_EQ(a.values[k].value, b.values[k].value) << f << " message " << a.values[k].message_index;
            EXPECT_EQ(a.values[k].key, b.values[k].key);
            ++n;
        }
    }
    return n;
}

fs::path synth(const test::TempDir& dir, const std::string& name, const std::string& options) {
    const fs::path out = dir / name;
    test::run_command(std::string(BDISP_BINARY) + " synth --out " + out.string() +
                      " --days 1 --levels opendata --steps 6 --run-hours 0 --analysis-hours 0 --seed 3 " + options +
                      " 2>&1");
    return out;
}

}  // namespace

TEST(ByteFloor, SynthArchivesOfBothEditionsOnRegularAndReducedGridsEqualEcCodesReadingOnlyTheirHeaders) {
    test::TempDir dir;
    int n = 0;
    for (const std::string edition : {"1", "2"})
        for (const std::string grid :
             {"--area 90/-180/-90/177.5 --grid-step 2.5", "--grid reduced_gg --gaussian-n 32", "--grid-step 0.25"}) {
            const fs::path arch = synth(dir, "a" + std::to_string(n++), "--edition " + edition + " " + grid);
            const Compared c = compare_folder(arch);
            // 2 files x 13 levels x 4 parameters, every one simple-packed without a bitmap.
            EXPECT_EQ(c.n_messages, 104) << edition << " " << grid;
            EXPECT_EQ(c.n_headers_only, c.n_messages) << edition << " " << grid;
            EXPECT_GT(c.n_values, 0);
            EXPECT_GT(compare_site_decodes(arch, 39.93, 9.70), 100) << edition << " " << grid;
        }
}

TEST(ByteFloor, AGlobalFieldIsReadWithoutItsPackedValues) {
    test::TempDir dir;
    for (const std::string edition : {"1", "2"}) {
        const fs::path arch =
            synth(dir, "g" + edition, "--edition " + edition + " --area 90/-180/-90/179 --grid-step 1");
        const Compared c = compare_folder(arch);
        ASSERT_EQ(c.n_headers_only, 104);
        // 360 x 181 points of 16 bits (u and v are constant fields: 0 bits) against headers of at
        // most a few hundred bytes.
        EXPECT_LT(c.header_bytes * 100, c.message_bytes) << edition;
        EXPECT_LT(c.header_bytes / static_cast<std::uint64_t>(c.n_headers_only), 400u) << edition;
    }
}

TEST(ByteFloor, EveryRealFileReadHeadersOnlyEqualsEcCodesAndTheWholeReading) {
    if (!fs::exists(test::realdata_dir())) GTEST_SKIP() << "no real GRIB folder " << test::realdata_dir();
    const Compared c = compare_folder(test::realdata_dir());
    EXPECT_GT(c.n_headers_only, 1000);  // GRIB1 and GRIB2, regular and Gaussian grids, model levels
    EXPECT_GT(c.n_values, 60000);
    EXPECT_GT(compare_site_decodes(test::realdata_dir(), 39.93, 9.70), 1000);
}

TEST(ByteFloor, ACorruptMessageReadHeadersOnlyFailsWithTheSentenceOfTheWholeReading) {
    test::TempDir dir;
    const fs::path arch = synth(dir, "a", "--edition 2");
    const fs::path good = grib_files_under(arch).front();
    std::ifstream in(good, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    GribFile probe(good, true);
    const auto first = probe.next();
    ASSERT_TRUE(first && first->headers_only);
    std::size_t len = 0;  // of the first message: GRIB2 octets 9-16
    for (int i = 8; i < 16; ++i) len = (len << 8) | static_cast<unsigned char>(bytes[static_cast<std::size_t>(i)]);
    auto mutant = [&](const std::string& name, const std::string& b) {
        const fs::path p = dir / name;
        std::ofstream(p, std::ios::binary) << b;
        std::string whole, heads;
        try {
            GribFile f(p);
            while (f.next()) {
            }
        } catch (const Error& e) {
            whole = e.what();
        }
        try {
            GribFile f(p, true);
            while (f.next()) {
            }
        } catch (const Error& e) {
            heads = e.what();
        }
        EXPECT_FALSE(whole.empty()) << name;
        EXPECT_EQ(heads, whole) << name;
    };
    std::string no_end = bytes.substr(0, len);
    no_end[len - 1] = '6';
    mutant("no_end.grib", no_end);                         // 7777 missing at the declared end
    mutant("truncated.grib", bytes.substr(0, len - 100));  // the file ends inside the values
    std::string short7 = bytes.substr(0, len);
    const std::size_t s7 = first->bytes.size() - 5;  // section 7 starts 5 bytes before the values
    short7[s7 + 3] = static_cast<char>(static_cast<unsigned char>(short7[s7 + 3]) - 1);  // one byte shorter
    mutant("short7.grib", short7);
}

// The content hash a reading gives (GribFile::content_hash, what `bdisp ingest` stores for a file
// the decoder reads whole): XXH64 of the file's bytes, the truth here computed from the bytes read
// into memory independently (core's xxh64 is checked against libxxhash's digests in test_db). It
// is given only when every byte was read: not when the packed values were skipped (headers only),
// not before the end.
TEST(ByteFloor, AFileReadWholeHasItsContentHashAndOneReadAtTheByteFloorHasNone) {
    test::TempDir dir;
    const fs::path path = dir / "global.grib2";
    GridDefinition grid;
    grid.north_deg = 90.0;
    grid.west_deg = -180.0;
    grid.south_deg = -90.0;
    grid.east_deg = 179.0;
    grid.step_deg = 1.0;
    GribWriter writer(2, grid, 16);
    std::vector<double> values(writer.latitudes_deg().size());
    for (std::size_t i = 0; i < values.size(); ++i)
        values[i] = 250.0 + 0.3 * writer.latitudes_deg()[i] + 0.01 * writer.longitudes_deg()[i];
    std::string bytes = "junk before the first message";
    for (long level : {850L, 500L, 250L}) {
        writer.encode({"an", 1'700'000'000, 0, 130, level}, values, bytes);
        bytes += "junk between messages";
    }
    std::ofstream(path, std::ios::binary) << bytes;
    const std::string truth = fmt::format("{:016x}", xxh64(std::as_bytes(std::span<const char>(bytes))));

    auto read_all = [&](bool headers_only) {
        GribFile f(path, headers_only);
        long n = 0, n_headers_only = 0;
        while (auto m = f.next()) {
            ++n;
            n_headers_only += m->headers_only ? 1 : 0;
            if (n == 1) {
                EXPECT_EQ(f.content_hash(), "") << "not read to its end yet";
            }
        }
        EXPECT_EQ(n, 3);
        EXPECT_EQ(n_headers_only, headers_only ? 3 : 0);
        return f.content_hash();
    };
    EXPECT_EQ(read_all(false), truth);
    EXPECT_EQ(read_all(true), "") << "the packed values (130 KB a message) were never read";

    // The decoder passes it on: the byte floor (bilinear, the default) reads the headers only; the
    // whole reading and the nearest point (ecCodes' search reads the values) read every byte.
    DecodeOptions floor, whole, nearest;
    whole.headers_only = false;
    nearest.interp = InterpMethod::nearest;
    EXPECT_EQ(SiteDecoder(39.9, 9.7, floor).decode_file(path).content_hash, "");
    const FileDecodeResult w = SiteDecoder(39.9, 9.7, whole).decode_file(path);
    EXPECT_EQ(w.content_hash, truth);
    EXPECT_EQ(w.n_used, 3);
    EXPECT_EQ(SiteDecoder(39.9, 9.7, nearest).decode_file(path).content_hash, truth);
}

// GribFile reads through a block of the file (64 KiB) that its seeks between a message's header and its
// tail stay inside: 600 small messages (about 600 bytes each, as an archive's regional fields) with junk
// between, 5 blocks and more, many of them across a block's edge. Read whole, each message's bytes are
// the file's at its offset and the content hash is the file's; read headers only, the same messages at
// the same offsets, their header bytes the file's (and a content hash, where one is given, the file's).
TEST(ByteFloor, SmallMessagesAcrossTheReadersBlocksAreTheFilesBytes) {
    test::TempDir dir;
    const fs::path path = dir / "regional.grib2";
    GridDefinition grid;
    grid.north_deg = 45.0;
    grid.west_deg = 0.0;
    grid.south_deg = 36.0;
    grid.east_deg = 19.0;
    grid.step_deg = 1.0;
    GribWriter writer(2, grid, 16);
    std::vector<double> values(writer.latitudes_deg().size());
    std::string bytes;
    std::vector<std::size_t> offsets;
    for (int i = 0; i < 600; ++i) {
        for (std::size_t k = 0; k < values.size(); ++k) values[k] = 250.0 + 0.1 * i + 0.01 * static_cast<double>(k);
        offsets.push_back(bytes.size());
        writer.encode({"fc", 1'700'000'000 + 43200L * (i % 7), 6, 130, 100 + i}, values, bytes);
        bytes += std::string(static_cast<std::size_t>(i % 13), 'x');  // junk of 0..12 bytes between
    }
    ASSERT_GT(bytes.size(), 5u * 65536u);
    std::ofstream(path, std::ios::binary) << bytes;
    const std::string truth = fmt::format("{:016x}", xxh64(std::as_bytes(std::span<const char>(bytes))));
    for (const bool headers_only : {false, true}) {
        GribFile f(path, headers_only);
        std::size_t n = 0;
        while (auto m = f.next()) {
            ASSERT_LT(n, offsets.size());
            EXPECT_EQ(m->offset, offsets[n]) << "message " << n + 1;
            EXPECT_EQ(m->headers_only, headers_only);
            ASSERT_LE(m->offset + m->bytes.size(), bytes.size());
            EXPECT_EQ(std::memcmp(m->bytes.data(), bytes.data() + m->offset, m->bytes.size()), 0)
                << "message " << n + 1 << (headers_only ? ", headers only" : "");
            ++n;
        }
        EXPECT_EQ(n, offsets.size());
        // Headers only, the packed values of 600-byte messages lie inside the blocks read for their headers:
        // where every byte was read the hash is given, and it is the file's.
        if (headers_only && f.content_hash().empty()) continue;
        EXPECT_EQ(f.content_hash(), truth) << (headers_only ? "headers only" : "whole");
    }
}
