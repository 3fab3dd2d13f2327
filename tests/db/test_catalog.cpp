// The catalog's ingest transaction and reads, on real SQLite files. The profile assembler here is
// a small one written for the test (complete when every isobaric level has t, u, v and z), so the
// catalog is tested without the GRIB stage; values are closed forms of the level.

#include "core/constants.hpp"
#include "core/error.hpp"
#include "db/catalog.hpp"
#include "db/database.hpp"
#include "db/schema.hpp"
#include "db/statement.hpp"
#include "db/transaction.hpp"
#include "db/value_sets.hpp"
#include "tests/db/catalog_dump.hpp"
#include "tests/db/catalog_test_data.hpp"
#include "tests/db/temp_dir.hpp"

#include <gtest/gtest.h>

#include <fmt/core.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <thread>

using namespace bdisp;
using namespace bdisp::db;
using namespace bdisp::test;

namespace {

const ProfileAssembler test_assembler_fn = test_assembler;

class CatalogIngest : public ::testing::Test {
protected:
    TempDir dir;
    Catalog cat{dir / "cat.sqlite", OpenMode::create};
    Site site = cat.ensure_site("arbatax", 39.9, 9.7);
};

}  // namespace

TEST_F(CatalogIngest, SiteIsCreatedOnceAndAnotherPositionIsAnError) {
    EXPECT_EQ(cat.ensure_site("arbatax", 39.9, 9.7).id, site.id);
    EXPECT_EQ(cat.ensure_site("arbatax", 39.9, -350.3).id, site.id) << "either longitude convention";
    const Site fiji = cat.ensure_site("fiji", -17.8, 178.0);
    EXPECT_EQ(cat.ensure_site("fiji", -17.8, -182.0).id, fiji.id);
    try {
        cat.ensure_site("arbatax", 40.0, 9.7);
        FAIL();
    } catch (const DataError& e) {
        EXPECT_NE(std::string(e.what()).find("site 'arbatax' is at lat 39.9 lon 9.7"), std::string::npos) << e.what();
    }
    EXPECT_NE(cat.ensure_site("kiruna", 67.9, 21.1).id, site.id);
    EXPECT_THROW(cat.ensure_site("bad", 91.0, 0.0), DataError);
    EXPECT_THROW(cat.require_site("nowhere"), DataError);
}

TEST_F(CatalogIngest, ACompleteFileStoresItsProfileWithTheClosedFormValues) {
    const ProfileKey k = fc_key(t0, 6);
    const auto r = cat.ingest_file(site, file_named("/a.grib"), decoded(values_for(k, {"t", "u", "v", "z"})),
                                   test_assembler, std::nullopt);
    EXPECT_FALSE(r.replaced);
    EXPECT_EQ(r.n_values, 16);
    EXPECT_EQ(r.n_complete, 1);
    EXPECT_TRUE(r.incomplete.empty());
    const auto profiles = cat.profiles({.site = "arbatax"});
    ASSERT_EQ(profiles.size(), 1u);
    EXPECT_EQ(profiles[0].key, k);
    EXPECT_EQ(profiles[0].key.valid_time(), t0 + 6 * 3600);
    ASSERT_EQ(profiles[0].levels.size(), 4u);
    for (std::size_t i = 0; i < 4; ++i) {
        const auto& l = profiles[0].levels[i];
        const double p = levels_pa[i];
        EXPECT_EQ(l.pressure_pa, p);
        EXPECT_DOUBLE_EQ(l.temperature_k, t_of(p, k));
        EXPECT_DOUBLE_EQ(l.u_m_s, u_of(p, k));
        EXPECT_DOUBLE_EQ(l.v_m_s, v_of(p, k));
        // h = R H / (R - H), H = 7000 ln(1e5/p) gpm; independent of the catalog's code path.
        const double h_gpm = 7000.0 * std::log(1e5 / p);
        EXPECT_NEAR(l.altitude_m, 6356766.0 * h_gpm / (6356766.0 - h_gpm), 1e-6);
    }
    const auto src = cat.sources(site.id);
    ASSERT_EQ(src.size(), 1u);
    EXPECT_EQ(src.at("/a.grib").status, "ok");
    EXPECT_EQ(src.at("/a.grib").n_messages, 18);
    EXPECT_EQ(src.at("/a.grib").n_used, 16);
    EXPECT_EQ(src.at("/a.grib").n_skipped, 2);
}

TEST_F(CatalogIngest, SplitArchiveGivesAProfileOnlyOnceBothFilesAreInWhateverTheOrder) {
    const ProfileKey k = an_key(t0);
    const auto tuv = decoded(values_for(k, {"t", "u", "v"}));
    const auto z = decoded(values_for(k, {"z"}));

    auto r1 = cat.ingest_file(site, file_named("/tuv.grib"), tuv, test_assembler, std::nullopt);
    EXPECT_EQ(r1.n_complete, 0);
    ASSERT_EQ(r1.incomplete.size(), 1u);
    EXPECT_EQ(r1.incomplete[0].missing.substr(0, 16), "z at 100000 Pa, ");
    EXPECT_EQ(cat.count_profiles(site.id), 0);
    ASSERT_EQ(cat.incomplete_profiles(site.id).size(), 1u);
    auto r2 = cat.ingest_file(site, file_named("/z.grib"), z, test_assembler, std::nullopt);
    EXPECT_EQ(r2.n_complete, 1);
    EXPECT_EQ(cat.count_profiles(site.id), 1);
    EXPECT_TRUE(cat.incomplete_profiles(site.id).empty());

    TempDir other;
    Catalog reversed(other / "cat.sqlite", OpenMode::create);
    const Site s2 = reversed.ensure_site("arbatax", 39.9, 9.7);
    reversed.ingest_file(s2, file_named("/z.grib"), z, test_assembler, std::nullopt);
    EXPECT_EQ(reversed.count_profiles(s2.id), 0);
    reversed.ingest_file(s2, file_named("/tuv.grib"), tuv, test_assembler, std::nullopt);
    EXPECT_EQ(dump(reversed), dump(cat));
}

TEST_F(CatalogIngest, AChangedFileReplacesWhatItGaveBefore) {
    const ProfileKey k1 = fc_key(t0, 6), k2 = fc_key(t0, 12);
    cat.ingest_file(site, file_named("/a.grib", "aaaa"), decoded(values_for(k1, {"t", "u", "v", "z"})), test_assembler,
                    std::nullopt);
    // Same path, new content: warmer by 10 K.
    auto warmer = values_for(k1, {"t", "u", "v", "z"});
    for (auto& fv : warmer)
        if (fv.variable == "t") fv.value += 10.0;
    auto r = cat.ingest_file(site, file_named("/a.grib", "bbbb"), decoded(warmer), test_assembler, std::nullopt);
    EXPECT_TRUE(r.replaced);
    auto p = cat.profiles({.site = "arbatax"});
    ASSERT_EQ(p.size(), 1u);
    EXPECT_DOUBLE_EQ(p[0].levels[0].temperature_k, t_of(100000, k1) + 10.0);
    EXPECT_EQ(cat.sources(site.id).at("/a.grib").file.content_hash, "bbbb");
    // Newer content holds another step only: the old key loses its values and its profile.
    r = cat.ingest_file(site, file_named("/a.grib", "cccc"), decoded(values_for(k2, {"t", "u", "v", "z"})),
                        test_assembler, std::nullopt);
    EXPECT_EQ(r.n_keys, 2);
    EXPECT_EQ(r.n_removed, 1);
    p = cat.profiles({.site = "arbatax"});
    ASSERT_EQ(p.size(), 1u);
    EXPECT_EQ(p[0].key, k2);
    Statement n(cat.database(), "SELECT count(*) FROM site_values");
    ASSERT_TRUE(n.step());
    EXPECT_EQ(n.column_int64(0), 16);
}

TEST_F(CatalogIngest, AChangedHalfOfASplitProfileMakesItIncompleteAgain) {
    const ProfileKey k = an_key(t0);
    cat.ingest_file(site, file_named("/tuv.grib"), decoded(values_for(k, {"t", "u", "v"})), test_assembler,
                    std::nullopt);
    cat.ingest_file(site, file_named("/z.grib", "z1"), decoded(values_for(k, {"z"})), test_assembler, std::nullopt);
    EXPECT_EQ(cat.count_profiles(site.id), 1);
    // z.grib now holds z for another time only.
    cat.ingest_file(site, file_named("/z.grib", "z2"), decoded(values_for(an_key(t0 + 43200), {"z"})), test_assembler,
                    std::nullopt);
    EXPECT_EQ(cat.count_profiles(site.id), 0);
    EXPECT_EQ(cat.incomplete_profiles(site.id).size(), 2u);
}

TEST_F(CatalogIngest, TwoFilesThatDisagreeFailTheSecondAndLeaveTheCatalogUnchanged) {
    const ProfileKey k = an_key(t0);
    cat.ingest_file(site, file_named("/a.grib"), decoded(values_for(k, {"t", "u", "v", "z"})), test_assembler,
                    std::nullopt);
    const std::string before = dump(cat);
    auto other = values_for(k, {"t"}, 101);
    other[2].value += 1.5;  // t at 50000 Pa
    try {
        cat.ingest_file(site, file_named("/b.grib"), decoded(other), test_assembler, std::nullopt);
        FAIL() << "the disagreement must throw";
    } catch (const DataError& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find("two messages disagree on t at 50000 Pa of an 2020-01-01T00:00:00Z"), std::string::npos)
            << msg;
        EXPECT_NE(msg.find("/a.grib message 3"), std::string::npos) << msg;
        EXPECT_NE(msg.find("/b.grib message 103"), std::string::npos) << msg;
    }
    EXPECT_EQ(dump(cat), before);
    // An identical copy elsewhere agrees: nothing changes in the profile.
    cat.ingest_file(site, file_named("/copy.grib"), decoded(values_for(k, {"t"}, 101)), test_assembler, std::nullopt);
    EXPECT_EQ(cat.profiles({.site = "arbatax"}).at(0).levels.at(2).temperature_k, t_of(50000, k));
}

TEST_F(CatalogIngest, TwoMessagesOfOneFileThatDisagreeFailIt) {
    auto v = values_for(an_key(t0), {"t", "u", "v", "z"});
    FieldValue dup = v[5];
    dup.value += 3.0;
    dup.message_index = 99;
    v.push_back(dup);
    const std::string before = dump(cat);
    EXPECT_THROW(cat.ingest_file(site, file_named("/a.grib"), decoded(v), test_assembler, std::nullopt), DataError);
    EXPECT_TRUE(cat.sources(site.id).empty());
    EXPECT_EQ(dump(cat), before);
}

TEST_F(CatalogIngest, AnAssemblerErrorRollsTheFileBack) {
    cat.ingest_file(site, file_named("/a.grib"), decoded(values_for(an_key(t0), {"t", "u", "v", "z"})), test_assembler,
                    std::nullopt);
    const std::string before = dump(cat);
    auto throwing = [](const ProfileKey&, const std::vector<FieldValue>&) -> AssembledProfile {
        throw DataError("the test assembler refuses");
    };
    EXPECT_THROW(cat.ingest_file(site, file_named("/b.grib"), decoded(values_for(an_key(t0 + 3600), {"t"})), throwing,
                                 std::nullopt),
                 DataError);
    EXPECT_EQ(dump(cat), before);
}

TEST_F(CatalogIngest, AFailedFileIsRecordedWithItsErrorAndNothingElse) {
    const auto run = cat.begin_run({"0.1.0", "ingest", "{}", "[]", t0});
    cat.record_failed(site, file_named("/bad.grib"), 0, "not a GRIB file", run);
    const auto src = cat.sources(site.id);
    ASSERT_EQ(src.size(), 1u);
    EXPECT_EQ(src.at("/bad.grib").status, "failed");
    EXPECT_EQ(src.at("/bad.grib").error_text, "not a GRIB file");
    EXPECT_EQ(cat.count_profiles(site.id), 0);
    // Fixed later: the same row becomes ok.
    cat.ingest_file(site, file_named("/bad.grib", "fixed"), decoded(values_for(an_key(t0), {"t", "u", "v", "z"})),
                    test_assembler, run);
    EXPECT_EQ(cat.sources(site.id).at("/bad.grib").status, "ok");
    EXPECT_EQ(cat.sources(site.id).at("/bad.grib").error_text, "");
    cat.end_run(run, t0 + 10, 0, "{}");
    Statement st(cat.database(), "SELECT ended_at, exit_code FROM runs WHERE run_id = ?1");
    st.bind(1, run);
    ASSERT_TRUE(st.step());
    EXPECT_EQ(st.column_int64(0), t0 + 10);
}

TEST_F(CatalogIngest, TheNotesOfAFileAreKeptWithItsSourcesRowAndGoWhenItFails) {
    DecodedFile d = decoded(values_for(an_key(t0), {"t", "u", "v", "z"}));
    d.notes = {
        "/a.grib, message 3, t at 1 Pa, is not stored: its bitmap marks every grid point around the site missing",
        "a second sentence"};
    cat.ingest_file(site, file_named("/a.grib"), d, test_assembler, std::nullopt);
    EXPECT_EQ(cat.sources(site.id).at("/a.grib").notes, d.notes);
    {
        // In the column as one sentence per line.
        Statement st(cat.database(), "SELECT notes FROM sources WHERE path = '/a.grib'");
        ASSERT_TRUE(st.step());
        EXPECT_EQ(st.column_text(0), d.notes[0] + "\n" + d.notes[1]);
    }
    // A new version of the file without notes clears them; a failed one has none.
    cat.ingest_file(site, file_named("/a.grib", "2"), decoded(values_for(an_key(t0), {"t", "u", "v", "z"})),
                    test_assembler, std::nullopt);
    EXPECT_TRUE(cat.sources(site.id).at("/a.grib").notes.empty());
    cat.ingest_file(site, file_named("/a.grib", "3"), d, test_assembler, std::nullopt);
    cat.record_failed(site, file_named("/a.grib", "4"), 0, "truncated", std::nullopt);
    EXPECT_TRUE(cat.sources(site.id).at("/a.grib").notes.empty());
    // A note is one sentence: a line break in it is refused, and nothing of the file is stored.
    DecodedFile bad = decoded(values_for(an_key(t0 + 3600), {"t", "u", "v", "z"}));
    bad.notes = {"two\nlines"};
    EXPECT_THROW(cat.ingest_file(site, file_named("/b.grib"), bad, test_assembler, std::nullopt), DataError);
    EXPECT_EQ(cat.sources(site.id).count("/b.grib"), 0u);
}

TEST(SchemaV4, AV3CatalogMigratesInPlaceKeepingItsSourcesAndValuesAndTakesNotes) {
    TempDir dir;
    const auto path = dir / "v3.sqlite";
    {
        // A catalog as a build of schema v3 left it (its three steps' SQL), holding one source and
        // its value.
        Database db(path, OpenMode::create);
        Transaction tx(db);
        for (int i = 0; i < 3; ++i) db.exec(migrations()[static_cast<std::size_t>(i)].sql);
        db.exec("PRAGMA user_version = 3");
        db.exec("INSERT INTO sites (name, lat_deg, lon_deg, created_at) VALUES ('arbatax', 39.93, 9.7, 0)");
        db.exec(
            "INSERT INTO sources (site_id, path, size_bytes, mtime, content_hash, decode_options, status, n_messages, "
            "n_used, n_skipped, error_text, ingested_at, run_id) VALUES (1, '/old.grib', 10, 1, 'abc', "
            "'interp=bilinear', 'ok', 3, 1, 2, NULL, 7, NULL)");
        db.exec(
            "INSERT INTO site_values (source_id, site_id, kind, base_time, step_h, ensemble_number, level_type, "
            "level, variable, value, message_index, pv_id) VALUES (1, 1, 'an', 0, 0, 0, 'isobaric', 50000, 't', "
            "250.125, 1, NULL)");
        tx.commit();
    }
    Catalog cat(path, OpenMode::read_write);
    EXPECT_EQ(cat.schema_version(), latest_schema_version());  // v4, and v5 (quick_hash) after it
    EXPECT_GE(latest_schema_version(), 5);
    const Site site = cat.require_site("arbatax");
    const auto src = cat.sources(site.id);
    ASSERT_EQ(src.size(), 1u);
    const SourceRecord& old = src.at("/old.grib");
    EXPECT_EQ(old.status, "ok");
    EXPECT_EQ(old.n_messages, 3);
    EXPECT_EQ(old.file.content_hash, "abc");
    EXPECT_EQ(old.file.quick_hash, "") << "rows of older runs have no quick identity";
    EXPECT_EQ(old.ingested_at, 7);
    EXPECT_TRUE(old.notes.empty());
    {
        Statement st(cat.database(), "SELECT value, notes IS NULL FROM site_values JOIN sources USING (source_id)");
        ASSERT_TRUE(st.step());
        EXPECT_EQ(st.column_double(0), 250.125);
        EXPECT_EQ(st.column_int64(1), 1);
    }
    DecodedFile d = decoded(values_for(an_key(t0), {"t", "u", "v", "z"}));
    d.notes = {"a note"};
    cat.ingest_file(site, file_named("/new.grib"), d, test_assembler, std::nullopt);
    EXPECT_EQ(cat.sources(site.id).at("/new.grib").notes, d.notes);
}

TEST_F(CatalogIngest, HybridPvArraysReachTheAssemblerIntact) {
    auto pv = std::make_shared<const std::vector<double>>(std::vector<double>{0.0, 2000.0, 0.0, 0.0, 0.5, 1.0});
    std::vector<FieldValue> v;
    for (double level : {1.0, 2.0}) {
        FieldValue fv;
        fv.key = an_key(t0);
        fv.level_type = LevelType::hybrid;
        fv.level = level;
        fv.variable = "t";
        fv.value = 250.0;
        fv.message_index = static_cast<long>(level);
        fv.pv = pv;
        v.push_back(fv);
    }
    std::vector<double> seen;
    auto assembler = [&](const ProfileKey&, const std::vector<FieldValue>& values) {
        EXPECT_EQ(values.size(), 2u);
        if (!values.empty() && values[0].pv) seen = *values[0].pv;
        return AssembledProfile{std::nullopt, "lnsp"};
    };
    cat.ingest_file(site, file_named("/ml.grib"), decoded(v), assembler, std::nullopt);
    EXPECT_EQ(seen, *pv);
    Statement n(cat.database(), "SELECT count(*) FROM pv_arrays");
    ASSERT_TRUE(n.step());
    EXPECT_EQ(n.column_int64(0), 1);
}

TEST_F(CatalogIngest, ReadsFilterByKindStepValidTimeAndMonth) {
    // Analyses every 12 h for 40 days from 2020-01-01, forecasts +6 h and +12 h of each 00 UTC base.
    std::vector<FieldValue> all;
    for (int d = 0; d < 40; ++d) {
        const UtcSeconds base = t0 + d * 86400;
        for (const auto& k : {an_key(base), an_key(base + 43200), fc_key(base, 6), fc_key(base, 12)}) {
            auto v = values_for(k, {"t", "u", "v", "z"});
            all.insert(all.end(), v.begin(), v.end());
        }
    }
    cat.ingest_file(site, file_named("/all.grib"), decoded(all), test_assembler, std::nullopt);
    EXPECT_EQ(cat.count_profiles(site.id), 160);
    EXPECT_EQ(cat.profiles({.site = "arbatax", .kind = ProfileKind::analysis}).size(), 80u);
    const auto fc12 = cat.profiles({.site = "arbatax", .kind = ProfileKind::forecast, .step_h = 12.0});
    ASSERT_EQ(fc12.size(), 40u);
    for (std::size_t i = 1; i < fc12.size(); ++i) EXPECT_LT(fc12[i - 1].key.base_time, fc12[i].key.base_time);
    // Valid times 2020-01-10T00Z .. 2020-01-11T00Z inclusive: analyses at 00, 12, 00.
    const auto window = cat.profiles(
        {.site = "arbatax", .kind = ProfileKind::analysis, .valid_from = t0 + 9 * 86400, .valid_to = t0 + 10 * 86400});
    EXPECT_EQ(window.size(), 3u);
    // February: days 31..39 of the 40 (2020-02-01 .. 2020-02-09).
    EXPECT_EQ(cat.profiles({.site = "arbatax", .kind = ProfileKind::analysis, .months = {2}}).size(), 18u);
    long n = 0;
    cat.for_each_profile({.site = "arbatax", .step_h = 6.0}, [&](const SiteProfile& p) {
        EXPECT_EQ(p.key.step_h, 6.0);
        ++n;
    });
    EXPECT_EQ(n, 40);
    EXPECT_THROW(cat.profiles({.site = "nowhere"}), DataError);
}

TEST(CatalogLevels, BlobRoundTripsEveryDoubleBitForBit) {
    std::vector<ProfileLevel> levels = {{100000.0, 110.5, -3.25, 1e-300, 288.15}, {1000.0, 31000.0, 40.0, -0.0, 226.5}};
    const auto blob = encode_levels(levels);
    EXPECT_EQ(blob.size(), 80u);
    const auto back = decode_levels(blob);
    ASSERT_EQ(back.size(), 2u);
    EXPECT_EQ(std::memcmp(back.data(), levels.data(), 80), 0);
    EXPECT_THROW(decode_levels(std::vector<std::byte>(41)), DataError);
}

TEST(ValueSets, AValueListReadsBackToTheBitAndNamesWhatIsNotOne) {
    // Doubles whose shortest text is long, tiny, huge and negative zero; levels of every type.
    std::vector<FieldValue> v;
    const double xs[] = {0.1, 1.0 / 3.0, 250.125, -0.0, 5e-324, 1.7976931348623157e308, -123456.789e-7, 50000.0};
    long m = 1;
    for (double x : xs) {
        FieldValue fv;
        fv.level_type = m % 3 == 0 ? LevelType::hybrid : m % 3 == 1 ? LevelType::isobaric : LevelType::surface;
        fv.level = x * 0.5;
        fv.variable = m % 2 ? "lnsp" : "t";
        fv.value = x;
        fv.message_index = m++;
        v.push_back(fv);
    }
    std::vector<std::int64_t> pv(v.size(), 0);
    pv[2] = 7;
    const std::vector<StoredValue> back = decode_value_list(encode_value_list(v, pv), "test");
    ASSERT_EQ(back.size(), v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
        EXPECT_EQ(back[i].level_type, v[i].level_type);
        EXPECT_EQ(std::signbit(back[i].value), std::signbit(v[i].value));
        EXPECT_EQ(back[i].value, v[i].value) << i;
        EXPECT_EQ(back[i].level, v[i].level) << i;
        EXPECT_EQ(back[i].variable, v[i].variable);
        EXPECT_EQ(back[i].message_index, v[i].message_index);
        EXPECT_EQ(back[i].pv_id, pv[i]);
    }
    EXPECT_TRUE(decode_value_list("[]", "x").empty());
    // SQLite's JSON of the v6 migration (REAL as printf's %!.17g, spaces allowed).
    const auto sql = decode_value_list("[[\"isobaric\",50000.0,\"t\",0.10000000000000001,3,null] ]", "x");
    ASSERT_EQ(sql.size(), 1u);
    EXPECT_EQ(sql[0].value, 0.1);
    try {
        (void)decode_value_list("[[\"isobaric\",1,\"t\"]]", "/a.grib at an 2007-01-01T00:00Z +0 h");
        FAIL();
    } catch (const DataError& e) {
        EXPECT_NE(std::string(e.what()).find("values of /a.grib at an 2007-01-01T00:00Z +0 h are not a value list"),
                  std::string::npos)
            << e.what();
    }
    FieldValue bad;
    bad.variable = "t\"";
    EXPECT_THROW((void)encode_value_list({bad}), DataError);
}

TEST(SchemaV6, AV5CatalogMovesItsValuesIntoSetsToTheBitAndAFileCompletesTheirProfile) {
    TempDir dir;
    const auto path = dir / "v5.sqlite";
    const ProfileKey k = an_key(t0);
    // t, u, v of a key in a catalog of schema v5 (one site_values row per value), z to come.
    const std::vector<FieldValue> tuv = values_for(k, {"t", "u", "v"});
    {
        Database db(path, OpenMode::create);
        Transaction tx(db);
        for (int i = 0; i < 5; ++i) db.exec(migrations()[static_cast<std::size_t>(i)].sql);
        db.exec("PRAGMA user_version = 5");
        db.exec("INSERT INTO sites (name, lat_deg, lon_deg, created_at) VALUES ('arbatax', 39.9, 9.7, 0)");
        db.exec(
            "INSERT INTO sources (site_id, path, size_bytes, mtime, content_hash, decode_options, status, n_messages, "
            "n_used, n_skipped, error_text, ingested_at, run_id) VALUES (1, '/tuv.grib', 10, 1, 'abc', "
            "'interp=bilinear', 'ok', 12, 12, 0, NULL, 7, NULL)");
        Statement ins(db,
                      "INSERT INTO site_values (source_id, site_id, kind, base_time, step_h, ensemble_number, "
                      "level_type, level, variable, value, message_index, pv_id) "
                      "VALUES (1, 1, 'an', ?1, 0, 0, 'isobaric', ?2, ?3, ?4, ?5, NULL)");
        for (const FieldValue& fv : tuv) {
            ins.bind(1, static_cast<std::int64_t>(k.base_time)).bind(2, fv.level).bind(3, fv.variable);
            ins.bind(4, fv.value).bind(5, fv.message_index);
            ins.run();
        }
        tx.commit();
    }
    Catalog cat(path, OpenMode::read_write);
    EXPECT_EQ(cat.schema_version(), latest_schema_version());
    {
        Statement n(cat.database(), "SELECT count(*), sum(n_values) FROM site_value_sets");
        ASSERT_TRUE(n.step());
        EXPECT_EQ(n.column_int64(0), 1) << "one set: one source, one key";
        EXPECT_EQ(n.column_int64(1), 12);
        // The view gives back every value to the bit.
        Statement st(cat.database(), "SELECT variable, level, value, message_index FROM site_values");
        std::map<long, double> by_message;
        while (st.step()) by_message[static_cast<long>(st.column_int64(3))] = st.column_double(2);
        ASSERT_EQ(by_message.size(), tuv.size());
        for (const FieldValue& fv : tuv) EXPECT_EQ(by_message[fv.message_index], fv.value);
    }
    const Site site = cat.require_site("arbatax");
    EXPECT_EQ(cat.incomplete_profiles(site.id).size(), 0u) << "v5 had no incomplete record in this test";
    cat.ingest_file(site, file_named("/z.grib"), decoded(values_for(k, {"z"}, 13)), test_assembler, std::nullopt);
    const auto p = cat.profiles({.site = "arbatax"});
    ASSERT_EQ(p.size(), 1u);
    ASSERT_EQ(p[0].levels.size(), levels_pa.size());
    for (const auto& l : p[0].levels) EXPECT_EQ(l.temperature_k, t_of(l.pressure_pa, k));
    EXPECT_EQ(catalog_invariant_violation(cat), "");
}

TEST_F(CatalogIngest, AFileThatFailsInABatchLeavesTheOthersAndAnUncommittedBatchLeavesNothing) {
    const ProfileKey k1 = an_key(t0), k2 = an_key(t0 + 21600), k3 = an_key(t0 + 43200);
    cat.begin_batch();
    EXPECT_TRUE(cat.in_batch());
    cat.ingest_file(site, file_named("/1.grib"), decoded(values_for(k1, {"t", "u", "v", "z"})), test_assembler,
                    std::nullopt);
    // Two messages of the file disagree: it fails, and its savepoint is rolled back.
    std::vector<FieldValue> bad = values_for(k2, {"t", "u", "v", "z", "t"});
    bad.back().value += 1.0;
    EXPECT_THROW(cat.ingest_file(site, file_named("/2.grib"), decoded(bad), test_assembler, std::nullopt), DataError);
    cat.record_failed(site, file_named("/2.grib"), 20, "two messages disagree", std::nullopt);
    cat.ingest_file(site, file_named("/3.grib"), decoded(values_for(k3, {"t", "u", "v", "z"})), test_assembler,
                    std::nullopt);
    cat.commit_batch();
    EXPECT_FALSE(cat.in_batch());
    EXPECT_EQ(cat.profiles({.site = "arbatax"}).size(), 2u);
    EXPECT_EQ(cat.sources(site.id).at("/2.grib").status, "failed");
    EXPECT_EQ(catalog_invariant_violation(cat), "");
    const std::string committed = catalog_content(cat);
    {
        // Another connection's view of a batch left open: nothing of it, before or after it is dropped.
        Catalog other(dir / "cat.sqlite", OpenMode::read_write);
        const Site s = other.require_site("arbatax");
        other.begin_batch();
        other.ingest_file(s, file_named("/4.grib"), decoded(values_for(an_key(t0 + 64800), {"t", "u", "v", "z"})),
                          test_assembler, std::nullopt);
        EXPECT_EQ(catalog_content(cat), committed);
    }
    EXPECT_EQ(catalog_content(cat), committed);
}

TEST_F(CatalogIngest, APreparedKeyGivesTheSameCatalogAsTheWriterAssemblingIt) {
    // The same files through prepared sets (the profile assembled off the writer) and without.
    const ProfileKey k = fc_key(t0, 6), k2 = fc_key(t0, 12);
    TempDir other_dir;
    Catalog plain(other_dir / "plain.sqlite", OpenMode::create);
    const Site plain_site = plain.ensure_site("arbatax", 39.9, 9.7);
    const std::vector<std::pair<std::string, DecodedFile>> files = {
        {"/a.grib", decoded(values_for(k, {"t", "u", "v"}))},
        {"/b.grib", decoded([&] {
             auto v = values_for(k, {"z"}, 13);
             for (auto& fv : values_for(k2, {"t", "u", "v", "z"}, 17)) v.push_back(fv);
             return v;
         }())}};
    for (const auto& [path, d] : files) {
        const SourceFile f = file_named(path);
        const auto sets = prepare_value_sets(f.path, d, &test_assembler_fn);
        const auto a = cat.ingest_file(site, f, d, sets, test_assembler, std::nullopt);
        const auto b = plain.ingest_file(plain_site, f, d, test_assembler, std::nullopt);
        EXPECT_EQ(a.n_complete, b.n_complete);
        EXPECT_EQ(a.incomplete.size(), b.incomplete.size());
    }
    EXPECT_EQ(catalog_content(cat), catalog_content(plain));
    EXPECT_EQ(cat.profiles({.site = "arbatax"}).size(), 2u);
}
