// The checks of a GRIB message on its bytes (ingest/grib_scan.hpp) and the multi-field split,
// hostile GRIB (docs/robustness.md). Every input is generated here from ecCodes samples or the real files;
// section offsets come from ecCodes' own keys (offsetSectionN, sectionNLength) of the clean message.

#include "ingest/grib_decoder.hpp"
#include "ingest/grib_file.hpp"
#include "ingest/grib_scan.hpp"
#include "tests/ingest/fixtures.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

using namespace bdisp;
using namespace bdisp::ingest;
using bdisp::test::TempDir;

namespace {

using Bytes = std::vector<unsigned char>;

using test::long_key;
using test::message_bytes;
using test::put_be;

long key(codes_handle* h, const char* k) { return long_key(h, k); }

/// A GRIB2 temperature at `level` hPa on the sample's regular lat-lon grid, t = base + lat (K).
CodesHandle t_message(long level, double base) {
    auto h = test::make_message("regular_ll_pl_grib2", {{"shortName", std::string("t")}, {"level", level}});
    test::fill_values(h.get(), [base](double lat, double) { return base + lat; });
    return h;
}

void write_bytes(const std::filesystem::path& p, const Bytes& b) { test::append_bytes(p, b); }

/// Expects check_and_split_message to refuse the bytes with a sentence containing `what`.
void expect_refused(const Bytes& m, const std::string& what) {
    try {
        (void)check_and_split_message(m);
        FAIL() << "expected DataError containing: " << what;
    } catch (const DataError& e) {
        EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
}

/// Two GRIB2 fields on one grid written as ONE message (sections 0, 1, 3, then 4-7 of each,
/// 8): the layout of regulation 92.1.3 that NCEP uses for u and v.
Bytes multi_field(codes_handle* a, codes_handle* b) {
    const Bytes ma = message_bytes(a), mb = message_bytes(b);
    Bytes out(ma.begin(), ma.begin() + key(a, "offsetSection4"));  // 0, 1, (2), 3
    auto append_4_to_7 = [&](const Bytes& m, codes_handle* h) {
        const long from = key(h, "offsetSection4"), to = key(h, "offsetSection8");
        out.insert(out.end(), m.begin() + from, m.begin() + to);
    };
    append_4_to_7(ma, a);
    append_4_to_7(mb, b);
    out.insert(out.end(), {'7', '7', '7', '7'});
    put_be(out, 8, out.size(), 8);
    return out;
}

std::vector<double> values_of(codes_handle* h) {
    size_t n = 0;
    EXPECT_EQ(codes_get_size(h, "values", &n), CODES_SUCCESS);
    std::vector<double> v(n);
    EXPECT_EQ(codes_get_double_array(h, "values", v.data(), &n), CODES_SUCCESS);
    return v;
}

}  // namespace

TEST(GribScan, SingleFieldMessagePassesUnchanged) {
    auto h = t_message(500, 250.0);
    const Bytes m = message_bytes(h.get());
    const auto fields = check_and_split_message(m);
    ASSERT_EQ(fields.size(), 1u);
    EXPECT_EQ(fields[0].bytes, m);
    EXPECT_EQ(fields[0].grid_key.substr(0, 2), "2:");
}

TEST(GribScan, RepeatedSectionsAreSplitIntoFieldsWithTheirOwnValues) {
    auto a = t_message(500, 250.0), b = t_message(850, 270.0);
    TempDir dir;
    const auto path = dir / "multi.grib2";
    write_bytes(path, multi_field(a.get(), b.get()));
    // ecCodes' own multi-field reader (grib_ls counts fields) sees the same two fields.
    const std::string ls = test::run_command("grib_ls -p level " + path.string());
    EXPECT_NE(ls.find("2 of 2 messages"), std::string::npos) << ls;
    GribFile f(path);
    auto m1 = f.next(), m2 = f.next();
    ASSERT_TRUE(m1 && m2);
    EXPECT_FALSE(f.next());
    EXPECT_EQ(key(m1->get(), "level"), 500);
    EXPECT_EQ(key(m2->get(), "level"), 850);
    EXPECT_EQ(values_of(m1->get()), values_of(a.get()));
    EXPECT_EQ(values_of(m2->get()), values_of(b.get()));
    EXPECT_EQ(m1->grid_key, m2->grid_key);
}

TEST(GribScan, LengthMismatchIsACorruptMessageNotAMultiFieldOne) {
    // Multi-field messages (docs/robustness.md): a 7777 before the declared end (8 more bytes, the last four 7777
    // again) once switched ecCodes' multi-field mode on.
    auto h = t_message(500, 250.0);
    Bytes m = message_bytes(h.get());
    m.insert(m.end(), {0, 0, 0, 0, '7', '7', '7', '7'});
    put_be(m, 8, m.size(), 8);
    expect_refused(m, "its end section 7777 is at byte");
}

TEST(GribScan, ZeroSectionLengthInARepeatedFieldIsRefused) {
    // The multi-field reader of ecCodes 2.28 looped forever on a zero section length.
    auto a = t_message(500, 250.0), b = t_message(850, 270.0);
    Bytes m = multi_field(a.get(), b.get());
    // The second field's section 4 starts where the first field's section 8 was.
    const auto second4 = static_cast<std::size_t>(key(a.get(), "offsetSection8"));
    put_be(m, second4, 0, 4);
    expect_refused(m, "declares a length of 0 bytes");
}

TEST(GribScan, GridSectionLongerThanTheMessageIsRefused) {
    // The md5GridSection look-up read past a section 3 whose length ran past the message.
    auto h = t_message(500, 250.0);
    Bytes m = message_bytes(h.get());
    put_be(m, static_cast<std::size_t>(key(h.get(), "offsetSection3")), m.size() * 4, 4);
    expect_refused(m, "past the end of the message");
}

TEST(GribScan, DeclaredPointsMustMatchTheGridDimensions) {
    auto h = t_message(500, 250.0);
    Bytes m = message_bytes(h.get());
    const auto s3 = static_cast<std::size_t>(key(h.get(), "offsetSection3"));
    put_be(m, s3 + 30, static_cast<std::uint64_t>(key(h.get(), "Ni") + 1), 4);  // octets 31-34: Ni
    expect_refused(m, "data points but its grid is");
}

TEST(GribScan, BitsPerValueOutOfRangeIsRefused) {
    auto h = t_message(500, 250.0);
    Bytes m = message_bytes(h.get());
    const auto s5 = static_cast<std::size_t>(key(h.get(), "offsetSection5"));
    m[s5 + 19] = 200;  // octet 20
    expect_refused(m, "bits per value 200 is outside 0..64");
}

TEST(GribScan, SimplePackingNeedingMoreDataThanPresentIsRefused) {
    auto h = t_message(500, 250.0);
    ASSERT_GT(key(h.get(), "bitsPerValue"), 0);
    Bytes m = message_bytes(h.get());
    const auto s5 = static_cast<std::size_t>(key(h.get(), "offsetSection5"));
    m[s5 + 19] = static_cast<unsigned char>(key(h.get(), "bitsPerValue") + 8);
    expect_refused(m, "its data section holds");
}

TEST(GribScan, PreviouslyDefinedBitmapWithoutOneIsRefused) {
    auto h = t_message(500, 250.0);
    Bytes m = message_bytes(h.get());
    m[static_cast<std::size_t>(key(h.get(), "offsetSection6")) + 5] = 254;
    expect_refused(m, "previously defined bitmap but none precedes it");
}

TEST(GribScan, Grib1SectionsThatDoNotAddUpAreRefused) {
    auto h = test::make_message("regular_ll_pl_grib1", {{"shortName", std::string("t")}, {"level", 500L}});
    test::fill_values(h.get(), [](double lat, double) { return 250.0 + lat; });
    Bytes m = message_bytes(h.get());
    ASSERT_EQ(check_and_split_message(m).size(), 1u);
    const auto s4 = static_cast<std::size_t>(key(h.get(), "offsetSection4"));
    put_be(m, s4, 11, 3);  // BDS of 11 bytes: the sections now end before 7777
    expect_refused(m, "its sections end at byte");
}

// fuzz_grib (2026-12-21): a GRIB1 BDS whose flags (octet 4) add "additional flags at octet 14" (0x10) to
// grid-point simple packing claims a matrix of values at each point; ecCodes 2.28 aborted the process on it
// (an assertion in its bitmap accessor). bdisp refuses it by its flags before ecCodes sees it; second-order
// packing (0x40 with 0x10, ECMWF's GRIB1) is not refused.
TEST(GribScan, Grib1MatrixOfValuesFlagIsRefusedBeforeECCodesSeesIt) {
    auto h = test::make_message("regular_ll_pl_grib1", {{"shortName", std::string("t")}, {"level", 500L}});
    test::fill_values(h.get(), [](double lat, double) { return 250.0 + lat; });
    Bytes m = message_bytes(h.get());
    const auto s4 = static_cast<std::size_t>(key(h.get(), "offsetSection4"));
    ASSERT_EQ(m[s4 + 3] & 0xF0, 0);  // grid point, simple, floating point, no additional flags
    Bytes matrix = m;
    matrix[s4 + 3] |= 0x10;
    expect_refused(matrix, "ask for a matrix of values at each grid point");
    Bytes second_order = m;
    second_order[s4 + 3] |= 0x50;
    try {
        (void)check_and_split_message(second_order);
    } catch (const DataError& e) {
        EXPECT_EQ(std::string(e.what()).find("matrix of values"), std::string::npos) << e.what();
    }
}

TEST(GribFile, DevZeroEndsQuicklyWithNoGribMessageFound) {
    GribFile f("/dev/zero");
    try {
        (void)f.next();
        FAIL() << "expected DataError";
    } catch (const DataError& e) {
        EXPECT_NE(std::string(e.what()).find("no GRIB message found in its first 1 MiB"), std::string::npos)
            << e.what();
    }
}

TEST(GribFile, SparseTwoGigabyteFileEndsQuicklyWithNoGribMessageFound) {
    TempDir dir;
    const auto path = dir / "big.grib";
    { std::ofstream(path.string()).put('x'); }
    std::filesystem::resize_file(path, std::uintmax_t{2} << 30);  // sparse: no disk used
    GribFile f(path);
    EXPECT_THROW((void)f.next(), DataError);
}

TEST(GribFile, DeclaredLengthBeyondTheFileIsTruncatedNotRead) {
    // ecCodes' own reader overflowed its buffer on such lengths; bdisp reads the bytes itself.
    auto h = t_message(500, 250.0);
    Bytes m = message_bytes(h.get());
    put_be(m, 8, std::uint64_t{1} << 40, 8);
    TempDir dir;
    write_bytes(dir / "long.grib2", m);
    GribFile f(dir / "long.grib2");
    try {
        (void)f.next();
        FAIL() << "expected GribError";
    } catch (const GribError& e) {
        EXPECT_NE(std::string(e.what()).find("more than the 2147483648 bdisp reads"), std::string::npos) << e.what();
        EXPECT_EQ(e.message_index(), 1);
    }
}

TEST(SiteInterpolator, GaussianNumberBeyondWhatTheRowsAllowIsRefused) {
    // Gaussian N (docs/robustness.md): N = 10^6 made ecCodes compute Gaussian latitudes for minutes.
    auto h = test::make_message("regular_gg_pl_grib2",
                                {{"dataType", std::string("an")}, {"shortName", std::string("t")}, {"level", 500L}});
    const long n = key(h.get(), "N");
    Bytes m = message_bytes(h.get());
    put_be(m, static_cast<std::size_t>(key(h.get(), "offsetSection3")) + 67, 1000000, 4);  // octets 68-71: N
    TempDir dir;
    write_bytes(dir / "gg.grib2", m);
    try {
        (void)decode_file(dir / "gg.grib2", 40.0, 9.0);
        FAIL() << "expected DataError";
    } catch (const DataError& e) {
        EXPECT_NE(std::string(e.what()).find("Gaussian number N = 1000000 does not fit"), std::string::npos)
            << e.what();
    }
    // The clean message decodes (the bound admits the true N).
    TempDir ok;
    write_bytes(ok / "gg.grib2", message_bytes(h.get()));
    EXPECT_GT(n, 0);
    EXPECT_EQ(decode_file(ok / "gg.grib2", 40.0, 9.0).n_used, 1);
}

TEST(RealData, CorruptRepeatedSectionOfARealMultiFieldMessageIsRefused) {
    // The real NCEP file holds u and v in one message; a zero length in its second field.
    const auto path = test::realdata("jswhit__pygrib__gfs.t12z.pgrbf120.2p5deg.grib2");
    if (!std::filesystem::exists(path)) GTEST_SKIP() << "real data not found: " << path;
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
    ASSERT_TRUE(f);
    for (;;) {
        RawMessage raw = read_raw_message(f.get(), GribFile::max_gap_bytes);
        ASSERT_EQ(raw.status, RawMessage::Status::message) << "no multi-field message in " << path;
        const Bytes m = raw.bytes;
        const auto fields = check_and_split_message(raw.bytes);
        if (fields.size() < 2) continue;
        // The first field's message: its section 4..7 span ends where the second field starts.
        CodesHandle h1(codes_handle_new_from_message_copy(nullptr, fields[0].bytes.data(), fields[0].bytes.size()));
        ASSERT_TRUE(h1);
        const std::size_t second = static_cast<std::size_t>(key(h1.get(), "offsetSection8"));
        Bytes bad = m;
        // Sections 0..7 of field 1 occupy the same bytes in the multi-field message as in its split copy
        // when the message starts with 0, 1, (2), 3, 4..7.
        put_be(bad, second, 0, 4);
        expect_refused(bad, "declares a length of 0 bytes");
        break;
    }
}
