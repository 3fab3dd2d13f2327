// Real GRIB files from public repositories (../shared/realdata, README.txt there). Each test skips
// when its file is absent.

#include "ingest/grib_decoder.hpp"
#include "ingest/grib_file.hpp"
#include "ingest/message_info.hpp"
#include "ingest/profile_assembler.hpp"
#include "tests/ingest/fixtures.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <thread>

using namespace bdisp;
using namespace bdisp::ingest;
using test::realdata;

namespace {

#define REQUIRE_FILE(path)                                                                    \
    do {                                                                                      \
        if (!std::filesystem::exists(path))                                                   \
            GTEST_SKIP() << "real GRIB file " << (path) << " is absent (set BDISP_REALDATA)"; \
    } while (0)

std::map<ProfileKey, std::vector<FieldValue>> by_key(const std::vector<FieldValue>& values) {
    return group_by_key(values);
}

void expect_error_mentions(const std::filesystem::path& path, const std::vector<std::string>& words) {
    try {
        (void)decode_file(path, 40.0, 10.0);
        ADD_FAILURE() << "expected DataError for " << path;
    } catch (const DataError& e) {
        const std::string what = e.what();
        for (const auto& w : words) EXPECT_NE(what.find(w), std::string::npos) << what;
    }
}

}  // namespace

TEST(RealData, ModelLevelForecastOverSardiniaGivesAPhysicalProfile) {
    const auto path = realdata("ecmwf__metview-python__forecast_ml.grib");
    REQUIRE_FILE(path);
    const auto r = decode_file(path, 39.93, 9.70);
    EXPECT_EQ(r.n_messages, 550);
    EXPECT_EQ(r.n_used, 550);  // t, u, v, q on 137 levels, lnsp, z
    const auto groups = by_key(r.values);
    ASSERT_EQ(groups.size(), 1u);
    const auto& [key, values] = *groups.begin();
    EXPECT_EQ(key.kind, ProfileKind::forecast);
    EXPECT_EQ(key.base_time, from_grib_date_time(20181114, 1200));
    EXPECT_DOUBLE_EQ(key.step_h, 24.0);
    const auto a = assemble_profile(key, values);
    ASSERT_TRUE(a.complete()) << a.missing_text();
    const auto& p = *a.profile;
    EXPECT_EQ(p.level_type, "hybrid");
    ASSERT_EQ(p.levels.size(), 137u);
    for (std::size_t i = 1; i < p.levels.size(); ++i) {
        EXPECT_GT(p.levels[i].altitude_m, p.levels[i - 1].altitude_m) << i;
        EXPECT_LT(p.levels[i].pressure_pa, p.levels[i - 1].pressure_pa) << i;
    }
    const auto lnsp =
        std::find_if(values.begin(), values.end(), [](const FieldValue& v) { return v.variable == "lnsp"; });
    ASSERT_NE(lnsp, values.end());
    const double ps_hpa = std::exp(lnsp->value) / 100.0;
    EXPECT_GT(ps_hpa, 950.0);
    EXPECT_LT(ps_hpa, 1050.0);
    // Lowest full level (~10 m above the ground, the site is near sea level), top near 80 km.
    EXPECT_GT(p.levels.front().altitude_m, 0.0);
    EXPECT_LT(p.levels.front().altitude_m, 400.0);
    EXPECT_GT(p.levels.back().altitude_m, 70000.0);
    EXPECT_LT(p.levels.back().altitude_m, 90000.0);
    EXPECT_NEAR(p.levels.back().pressure_pa, 1.0, 0.5);  // L137 top full level: 0.01 hPa
    for (const auto& l : p.levels) {
        EXPECT_GT(l.temperature_k, 150.0);
        EXPECT_LT(l.temperature_k, 320.0);
        EXPECT_LT(std::hypot(l.u_m_s, l.v_m_s), 200.0);
    }
    // A standard-atmosphere check: 500 hPa lies between 5 and 6.2 km.
    const auto it =
        std::find_if(p.levels.begin(), p.levels.end(), [](const ProfileLevel& l) { return l.pressure_pa < 50000.0; });
    ASSERT_NE(it, p.levels.end());
    EXPECT_GT(it->altitude_m, 5000.0);
    EXPECT_LT(it->altitude_m, 6200.0);
}

TEST(RealData, MetviewForecastPlus120hPairsWithTheAnalysisValidAtTheSameTime) {
    std::vector<FieldValue> all;
    for (const char* var : {"t", "u", "v", "w"})
        for (const char* kind : {"an", "oper"}) {
            const auto path = realdata(std::string("ecmwf__metview-python__") + kind + "_" + var + "_pl.grib");
            REQUIRE_FILE(path);
            const auto r = decode_file(path, 40.0, 10.0);
            if (std::string(var) == "w") {
                EXPECT_EQ(r.n_used, 0);
                EXPECT_EQ(r.skip_reasons.at("shortName w"), r.n_messages);
            }
            all.insert(all.end(), r.values.begin(), r.values.end());
        }
    const auto groups = by_key(all);
    ProfileKey fc;
    fc.kind = ProfileKind::forecast;
    fc.base_time = from_grib_date_time(20160925, 0);
    fc.step_h = 120.0;
    ProfileKey an;
    an.kind = ProfileKind::analysis;
    an.base_time = from_grib_date_time(20160930, 0);
    ASSERT_TRUE(groups.count(fc));
    ASSERT_TRUE(groups.count(an));
    EXPECT_EQ(fc.valid_time(), an.valid_time());
    EXPECT_EQ(groups.at(fc).size(), 6u);  // t, u, v at 500 and 850 hPa
    EXPECT_EQ(groups.at(an).size(), 6u);
    std::size_t n_an = 0;
    for (const auto& [k, v] : groups) n_an += k.kind == ProfileKind::analysis;
    EXPECT_EQ(n_an, 13u);
    // These files hold no geopotential: the assembler says so precisely.
    const auto a = assemble_profile(fc, groups.at(fc));
    EXPECT_FALSE(a.complete());
    EXPECT_EQ(a.missing_text(), "z or gh at 850 hPa, 500 hPa");
    // The 40N 10E point is a grid point of the 10-degree grid: bilinear = nearest = grib_get -l.
    const auto truth = test::grib_get_nearest(realdata("ecmwf__metview-python__oper_t_pl.grib"), 40.0, 10.0);
    const auto r = decode_file(realdata("ecmwf__metview-python__oper_t_pl.grib"), 40.0, 10.0);
    ASSERT_EQ(truth.size(), r.values.size());
    for (std::size_t i = 0; i < truth.size(); ++i) EXPECT_DOUBLE_EQ(r.values[i].value, truth[i]);
}

TEST(RealData, EarthkitPressureLevelsGiveCompleteProfiles) {
    const auto path = realdata("ecmwf__earthkit-data__pl_regular_ll.grib");
    REQUIRE_FILE(path);
    const auto r = decode_file(path, 39.93, 9.70);
    EXPECT_EQ(r.n_messages, 240);
    EXPECT_EQ(r.n_used, 192);  // r (relative humidity) skipped
    EXPECT_EQ(r.skip_reasons.at("shortName r"), 48);
    const auto groups = by_key(r.values);
    EXPECT_EQ(groups.size(), 8u);  // 4 base times x steps 0, 6
    std::set<double> steps;
    for (const auto& [key, values] : groups) {
        steps.insert(key.step_h);
        const auto a = assemble_profile(key, values);
        ASSERT_TRUE(a.complete()) << a.missing_text();
        ASSERT_EQ(a.profile->levels.size(), 6u);
        for (std::size_t i = 1; i < 6; ++i)
            EXPECT_GT(a.profile->levels[i].altitude_m, a.profile->levels[i - 1].altitude_m);
        EXPECT_NEAR(a.profile->levels[3].altitude_m, 5600.0, 500.0);  // 500 hPa
    }
    EXPECT_EQ(steps, (std::set<double>{0.0, 6.0}));
    // With --analysis-from-step0 the step-0 forecasts stand in for analyses.
    const auto r0 = decode_file(path, 39.93, 9.70, DecodeOptions{InterpMethod::bilinear, true});
    std::size_t n_an = 0;
    for (const auto& [key, v] : by_key(r0.values)) n_an += key.kind == ProfileKind::analysis;
    EXPECT_EQ(n_an, 4u);
}

TEST(RealData, GfsGrib2WithGeopotentialHeightAndComplexPacking) {
    const auto path = realdata("jswhit__pygrib__gfs.grb");
    REQUIRE_FILE(path);
    const auto r = decode_file(path, 39.93, 9.70);
    EXPECT_EQ(r.n_messages, 344);  // 308 messages, some holding two fields (u and v): counted as grib_ls does
    EXPECT_GT(r.n_skipped, 100);
    const auto groups = by_key(r.values);
    ASSERT_EQ(groups.size(), 1u);
    const auto& [key, values] = *groups.begin();
    EXPECT_DOUBLE_EQ(key.step_h, 72.0);
    EXPECT_TRUE(std::any_of(values.begin(), values.end(), [](const FieldValue& v) { return v.variable == "gh"; }));
    const auto a = assemble_profile(key, values);
    ASSERT_TRUE(a.complete()) << a.missing_text();
    EXPECT_GE(a.profile->levels.size(), 20u);
    const auto& top = a.profile->levels.back();
    EXPECT_LE(top.pressure_pa, 1000.0 + 1e-9);  // 10 hPa
    EXPECT_GT(top.altitude_m, 29000.0);
    EXPECT_LT(top.altitude_m, 33000.0);
    // Nearest values equal ecCodes' own (grib_get -l) for every message of the file.
    const auto truth = test::grib_get_nearest(path, 39.93, 9.70);
    ASSERT_EQ(truth.size(), 344u);
    const auto rn = decode_file(path, 39.93, 9.70, DecodeOptions{InterpMethod::nearest, false});
    for (const auto& v : rn.values)
        EXPECT_DOUBLE_EQ(v.value, truth[static_cast<std::size_t>(v.message_index - 1)]) << v.message_index;
}

TEST(RealData, OpenDataCcsdsPackingDecodes) {
    const auto path = realdata("noritada__grib-rs__20240101000000-0h-oper-fc.grib2.0-10");
    REQUIRE_FILE(path);
    const auto rn = decode_file(path, 39.93, 9.70, DecodeOptions{InterpMethod::nearest, false});
    EXPECT_EQ(rn.n_messages, 10);
    ASSERT_GT(rn.n_used, 0);
    const auto truth = test::grib_get_nearest(path, 39.93, 9.70);
    ASSERT_EQ(truth.size(), 10u);
    for (const auto& v : rn.values) {
        EXPECT_EQ(v.variable, "gh");
        EXPECT_DOUBLE_EQ(v.value, truth[static_cast<std::size_t>(v.message_index - 1)]) << v.message_index;
    }
    // Grid 180..179.6 deg: the site at 9.7E is inside; bilinear stays within the nearest neighbours' range.
    const auto rb = decode_file(path, 39.93, 9.70);
    ASSERT_EQ(rb.values.size(), rn.values.size());
    for (std::size_t i = 0; i < rb.values.size(); ++i) EXPECT_NEAR(rb.values[i].value, rn.values[i].value, 50.0);
}

TEST(RealData, LevelsInPascalAreKept) {
    const auto path = realdata("ecmwf__cfgrib__hpa_and_pa.grib");
    REQUIRE_FILE(path);
    const auto r = decode_file(path, 39.93, 9.70);
    // t at 1 hPa, 10 Pa and 1 Pa; the 1 Pa field is missing everywhere (bitmap), so it is skipped.
    EXPECT_EQ(r.n_messages, 3);
    ASSERT_EQ(r.values.size(), 2u);
    EXPECT_EQ(r.skip_reasons.at("missing at the site (bitmap)"), 1);
    // ... and said: grib_ls gives numberOfValues 0 of numberOfDataPoints 2664 for it.
    ASSERT_EQ(r.notes.size(), 1u);
    EXPECT_EQ(r.notes[0],
              "message 3, t at 1 Pa, is not stored: its bitmap marks every grid point around the site "
              "missing (0 of the field's 2664 points have a value)");
    EXPECT_EQ(nothing_used_text(r), "");
    std::set<double> levels;
    for (const auto& v : r.values) levels.insert(v.level);
    EXPECT_EQ(levels, (std::set<double>{10.0, 100.0}));
    const auto truth = test::grib_get_nearest(path, 39.93, 9.70);
    const auto rn = decode_file(path, 39.93, 9.70, DecodeOptions{InterpMethod::nearest, false});
    ASSERT_EQ(rn.values.size(), 2u);
    for (const auto& v : rn.values) EXPECT_DOUBLE_EQ(v.value, truth[static_cast<std::size_t>(v.message_index - 1)]);
}

TEST(RealData, AFileOfRelativeHumidityOnlySaysWhatItHoldsAndWhatIsNeeded) {
    const auto path = realdata("ecmwf__earthkit-data__r_2020-09-22T12-00-00_0.grib");
    REQUIRE_FILE(path);
    const auto r = decode_file(path, 39.93, 9.70);
    EXPECT_EQ(r.n_messages, 6);
    EXPECT_EQ(r.n_used, 0);
    EXPECT_TRUE(r.notes.empty());
    EXPECT_EQ(nothing_used_text(r), path.string() +
                                        ": none of its 6 messages is a field bdisp uses (found: shortName r "
                                        "(6 messages)); bdisp needs u, v, t and z or gh on pressure levels, "
                                        "or t, u, v, q on model levels with lnsp and the surface z");
    // A file that gives values needs no such sentence.
    const auto t = decode_file(realdata("ecmwf__earthkit-data__t_2020-09-22T12-00-00_0.grib"), 39.93, 9.70);
    EXPECT_EQ(t.n_used, 6);
    EXPECT_EQ(nothing_used_text(t), "");
}

TEST(RealData, SphericalHarmonicsGiveTheClearError) {
    for (const char* name :
         {"ecmwf__cfgrib__spherical_harmonics.grib", "jswhit__pygrib__spherical_pressure_level.grib1"}) {
        const auto path = realdata(name);
        REQUIRE_FILE(path);
        expect_error_mentions(path, {path.string(), "message 1", "spherical harmonics", "grid=0.25/0.25"});
    }
}

TEST(RealData, NearestEqualsGribGetOnModelLevels) {
    const auto path = realdata("ecmwf__metview-python__forecast_ml.grib");
    REQUIRE_FILE(path);
    const auto truth = test::grib_get_nearest(path, 39.93, 9.70);
    const auto r = decode_file(path, 39.93, 9.70, DecodeOptions{InterpMethod::nearest, false});
    ASSERT_EQ(truth.size(), 550u);
    for (const auto& v : r.values)
        EXPECT_DOUBLE_EQ(v.value, truth[static_cast<std::size_t>(v.message_index - 1)]) << v.message_index;
}

TEST(RealData, SiteOutsideALimitedAreaIsADataError) {
    const auto path = realdata("ecmwf__metview-python__forecast_ml.grib");
    REQUIRE_FILE(path);
    try {
        (void)decode_file(path, 10.0, 9.7);
        FAIL() << "expected DataError";
    } catch (const DataError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find(path.string()), std::string::npos) << what;
        EXPECT_NE(what.find("outside"), std::string::npos) << what;
    }
}

TEST(RealData, EnsembleMembersAreNeverMixed) {
    const auto path = realdata("ecmwf__metview-python__ztu_multi_dim.grib");
    REQUIRE_FILE(path);
    const auto r = decode_file(path, 30.0, 10.0);
    std::set<long> members;
    for (const auto& [key, values] : by_key(r.values)) {
        members.insert(key.ensemble_number);
        EXPECT_EQ(values.size(), 12u);  // t, u, z at 4 levels
    }
    EXPECT_EQ(members, (std::set<long>{1, 2, 3, 4, 5, 6}));
}

TEST(RealData, ConceptCacheGivesWhatEcCodesGivesForEveryMessage) {
    if (!std::filesystem::exists(test::realdata_dir())) GTEST_SKIP() << "no real GRIB folder " << test::realdata_dir();
    ConceptCache cache;
    long n = 0;
    for (const auto& e : std::filesystem::directory_iterator(test::realdata_dir())) {
        if (!looks_like_grib(e.path())) continue;
        // Messages of a file share identities, so most are served from the cache.
        for (int pass = 0; pass < 1; ++pass) {
            GribFile f(e.path());
            while (auto m = f.next()) {
                const auto c = cache.get(m->get(), e.path().string(), m->index);
                char buf[256];
                size_t len = sizeof buf;
                ASSERT_EQ(codes_get_string(m->get(), "shortName", buf, &len), CODES_SUCCESS);
                EXPECT_EQ(c.short_name, buf) << e.path() << " message " << m->index;
                len = sizeof buf;
                ASSERT_EQ(codes_get_string(m->get(), "typeOfLevel", buf, &len), CODES_SUCCESS);
                EXPECT_EQ(c.type_of_level, buf) << e.path() << " message " << m->index;
                len = sizeof buf;
                ASSERT_EQ(codes_get_string(m->get(), "gridType", buf, &len), CODES_SUCCESS);
                EXPECT_EQ(c.grid_type, buf) << e.path() << " message " << m->index;
                ++n;
            }
        }
    }
    EXPECT_GT(n, 1000);
}

TEST(RealData, DecodingOnTwoThreadsGivesTheSameValues) {
    if (!std::filesystem::exists(test::realdata_dir())) GTEST_SKIP() << "no real GRIB folder " << test::realdata_dir();
    std::vector<std::filesystem::path> files;
    for (const char* name : {"ecmwf__earthkit-data__pl_regular_ll.grib", "jswhit__pygrib__gfs.grb",
                             "ecmwf__metview-python__forecast_ml.grib", "ecmwf__metview-python__ztu_multi_dim.grib"})
        files.push_back(realdata(name));
    const SiteDecoder shared(39.93, 9.70);
    std::vector<FileDecodeResult> parallel(files.size());
    {
        std::vector<std::thread> threads;
        for (int t = 0; t < 2; ++t)
            threads.emplace_back([&, t] {
                for (std::size_t i = static_cast<std::size_t>(t); i < files.size(); i += 2)
                    parallel[i] = shared.decode_file(files[i]);
            });
        for (auto& th : threads) th.join();
    }
    for (std::size_t i = 0; i < files.size(); ++i) {
        const auto seq = decode_file(files[i], 39.93, 9.70);
        ASSERT_EQ(seq.values.size(), parallel[i].values.size()) << files[i];
        for (std::size_t k = 0; k < seq.values.size(); ++k) {
            EXPECT_EQ(seq.values[k].value, parallel[i].values[k].value);
            EXPECT_EQ(seq.values[k].key, parallel[i].values[k].key);
        }
    }
}

TEST(RealData, OwnSimplePackingDecodeEqualsEcCodesValues) {
    if (!std::filesystem::exists(test::realdata_dir())) GTEST_SKIP() << "no real GRIB folder " << test::realdata_dir();
    long n_checked = 0;
    for (const auto& e : std::filesystem::directory_iterator(test::realdata_dir())) {
        if (!looks_like_grib(e.path())) continue;
        GribFile f(e.path());
        while (auto m = f.next()) {
            size_t size = 0;
            ASSERT_EQ(codes_get_size(m->get(), "values", &size), CODES_SUCCESS);
            if (size < 2) continue;
            const std::vector<int> index = {0, 1, static_cast<int>(size / 3), static_cast<int>(size / 2),
                                            static_cast<int>(size - 1)};
            std::vector<double> ours;
            if (!detail::decode_simple_elements(m->get(), index, ours)) continue;
            std::vector<double> all(size);
            ASSERT_EQ(codes_get_double_array(m->get(), "values", all.data(), &size), CODES_SUCCESS);
            for (std::size_t k = 0; k < index.size(); ++k)
                EXPECT_DOUBLE_EQ(ours[k], all[static_cast<std::size_t>(index[k])])
                    << e.path() << " message " << m->index;
            ++n_checked;
        }
    }
    EXPECT_GT(n_checked, 1000);
}

TEST(RealData, Era5AnalysisEnsembleMembersStayApart) {
    const auto path = realdata("ecmwf__cfgrib__era5-levels-members.grib");
    REQUIRE_FILE(path);
    const auto r = decode_file(path, 39.93, 9.70);
    EXPECT_EQ(r.n_used, 160);
    const auto groups = by_key(r.values);
    EXPECT_EQ(groups.size(), 40u);  // 4 analysis times x 10 members
    for (const auto& [key, values] : groups) {
        EXPECT_EQ(key.kind, ProfileKind::analysis);
        EXPECT_EQ(values.size(), 4u);                  // t, z at 500 and 850 hPa
        const auto a = assemble_profile(key, values);  // no "two different values" error
        EXPECT_EQ(a.missing_text(), "u at 850 hPa, 500 hPa; v at 850 hPa, 500 hPa");
    }
}

TEST(RealData, SparseModelLevelsAreReportedPrecisely) {
    const auto path = realdata("ecmwf__earthkit-data__ml_data.grib");
    REQUIRE_FILE(path);
    const auto r = decode_file(path, 0.0, 0.0);
    const auto groups = by_key(r.values);
    ASSERT_EQ(groups.size(), 1u);
    const auto a = assemble_profile(groups.begin()->first, groups.begin()->second);
    ASSERT_FALSE(a.complete());
    const std::string text = a.missing_text();
    // t every 4th level (1, 5, ..., 137), lnsp present, no u, v, q, no surface z.
    EXPECT_NE(text.find("z (surface geopotential)"), std::string::npos) << text;
    EXPECT_NE(text.find("t at model levels 2-4, 6-8"), std::string::npos) << text;
    EXPECT_NE(text.find("q at model levels 1-137"), std::string::npos) << text;
    EXPECT_EQ(text.find("lnsp"), std::string::npos) << text;
}

namespace {

struct KindCounts {
    long n = 0, n_from_kind = 0;
};

// Classifies every message of `files` both by ecCodes (classify_message on its own handle) and,
// once a message of its kind (message_kind) was seen in the file, from the first one's keys and
// its own level octets (classify_keys), and expects the same slot and skip reason.
KindCounts expect_kinds_classify_as_eccodes(const std::vector<std::filesystem::path>& files) {
    KindCounts k;
    const SelectOptions select{false};
    for (const auto& file : files) {
        const std::string path = file.string();
        std::map<std::string, MessageKeys> kinds;
        GribFile f(file);
        while (auto m = f.next()) {
            ++k.n;
            std::optional<Classification> truth;
            std::string truth_error;
            MessageKeys keys;
            try {
                truth = classify_message(m->get(), select, path, m->index, nullptr, &keys);
            } catch (const DataError& x) {
                truth_error = x.what();
            }
            const std::optional<MessageKind> kind = message_kind(m->bytes);
            const std::string where = path + " message " + std::to_string(m->index);
            EXPECT_TRUE(kind) << where;
            if (!kind) continue;
            const auto known = kinds.find(kind->key);
            if (known == kinds.end()) {
                if (truth) kinds.emplace(kind->key, keys);
                continue;
            }
            std::optional<Classification> c;
            std::string error;
            try {
                c = classify_keys(known->second, kind->level, select, path, m->index);
            } catch (const DataError& x) {
                error = x.what();
            }
            if (!c && error.empty()) continue;  // the kind's keys do not hold what this one needs: ecCodes decides
            ++k.n_from_kind;
            EXPECT_EQ(error, truth_error) << where;
            if (!c || !truth) continue;
            EXPECT_EQ(c->skip_reason, truth->skip_reason) << where;
            EXPECT_EQ(c->slot.has_value(), truth->slot.has_value()) << where;
            if (!c->slot || !truth->slot) continue;
            EXPECT_TRUE(c->slot->key == truth->slot->key) << where;
            EXPECT_EQ(c->slot->level_type, truth->slot->level_type) << where;
            EXPECT_EQ(c->slot->level, truth->slot->level) << where;  // to the bit
            EXPECT_EQ(c->slot->variable, truth->slot->variable) << where;
            EXPECT_EQ(c->slot->grid_type, truth->slot->grid_type) << where;
        }
    }
    return k;
}

}  // namespace

// A message of a kind already seen is classified from the first one's keys and its own level
// octets: the same slot and skip reason as ecCodes gives it, for every message of the real files.
TEST(RealData, MessagesOfAKindSeenAreClassifiedAsEcCodesClassifiesThem) {
    if (!std::filesystem::exists(test::realdata_dir())) GTEST_SKIP() << "no real GRIB folder " << test::realdata_dir();
    std::vector<std::filesystem::path> files;
    for (const auto& e : std::filesystem::directory_iterator(test::realdata_dir()))
        if (looks_like_grib(e.path())) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    const KindCounts all = expect_kinds_classify_as_eccodes(files);
    EXPECT_GT(all.n, 2000);
    EXPECT_GT(all.n_from_kind, all.n / 2) << all.n_from_kind << " of " << all.n;
    // The IFS model-level file's 550 messages are 6 kinds (t, u, v, q on the 137 levels, lnsp and z).
    const auto ml = realdata("ecmwf__metview-python__forecast_ml.grib");
    const KindCounts ifs = expect_kinds_classify_as_eccodes({ml});
    EXPECT_EQ(ifs.n, 550);
    EXPECT_GE(ifs.n_from_kind, 540) << ifs.n_from_kind;
}

// The same on pressure levels of both editions (GRIB1 levels in hPa; GRIB2 levels in Pa, where the
// type of level of a kind may be isobaricInhPa or isobaricInPa) and on a reduced Gaussian grid.
TEST(MessageKinds, SynthArchivesOfBothEditionsAreClassifiedAsEcCodesClassifiesThem) {
    const test::TempDir dir;
    for (const std::string options : {"--edition 1", "--edition 2 --height-param gh --layout mixed",
                                      "--edition 2 --grid reduced_gg --gaussian-n 32"}) {
        const auto out = dir / ("archive" + std::to_string(options.size()));
        test::run_command(std::string(BDISP_BINARY) + " synth --out " + out.string() +
                          " --days 1 --levels opendata --steps 6,18 --run-hours 0 " + options + " 2>&1");
        std::vector<std::filesystem::path> files;
        for (const auto& e : std::filesystem::recursive_directory_iterator(out))
            if (e.is_regular_file() && e.path().extension() == ".grib") files.push_back(e.path());
        std::sort(files.begin(), files.end());
        const KindCounts k = expect_kinds_classify_as_eccodes(files);
        EXPECT_GT(k.n, 100) << options;
        EXPECT_GT(k.n_from_kind, k.n / 2) << options << ": " << k.n_from_kind << " of " << k.n;
    }
}
