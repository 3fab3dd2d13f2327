// Header templates (docs/ingest.md): a message of a kind seen before is classified from what
// ecCodes said of that kind, with its date and step decoded from its bytes, and no ecCodes handle.
// Truth: ecCodes' classification of every message (classify_message on its own handle), and the decode that
// asks ecCodes of every message (DecodeOptions::header_templates = false), on synth archives of both
// editions (several days, runs and steps, analyses and forecasts) and on every real file of
// ../shared/realdata.

#include "core/error.hpp"
#include "ingest/grib_decoder.hpp"
#include "ingest/grib_file.hpp"
#include "ingest/message_info.hpp"
#include "tests/ingest/fixtures.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

using namespace bdisp;
using namespace bdisp::ingest;
namespace fs = std::filesystem;

namespace {

struct Counts {
    long n_messages = 0, n_templated = 0, n_found = 0;
    std::size_t n_kinds = 0;  ///< kinds the cache learnt
};

// Learns every message of `files` into one cache, then checks that each message the cache knows
// is classified as ecCodes' keys of that message itself classify it.
Counts compare_keys(const std::vector<fs::path>& files) {
    const SelectOptions select;
    TemplateCache cache;
    for (const auto& f : files) {
        GribFile file(f, true);
        while (auto m = file.next()) {
            const auto t = m->simple ? header_template(m->bytes) : std::nullopt;
            if (!t) continue;
            try {
                MessageKeys read;
                (void)classify_message(m->get(), select, f.string(), m->index, nullptr, &read);
                cache.learn(*t, read);
            } catch (const Error&) {  // a key ecCodes cannot read: never learnt
            }
        }
    }
    Counts c;
    c.n_kinds = cache.size();
    for (const auto& f : files) {
        GribFile file(f, true);
        while (auto m = file.next()) {
            ++c.n_messages;
            const auto t = m->simple ? header_template(m->bytes) : std::nullopt;
            if (!t) continue;
            ++c.n_templated;
            const std::optional<MessageKeys> got = cache.find(*t);
            if (!got) continue;
            const std::optional<Classification> known = classify_keys(*got, t->level, select, f.string(), m->index);
            if (!known) continue;
            ++c.n_found;
            const Classification want = classify_message(m->get(), select, f.string(), m->index);
            const std::string at = f.string() + " message " + std::to_string(m->index);
            EXPECT_EQ(known->skip_reason, want.skip_reason) << at;
            EXPECT_EQ(known->slot.has_value(), want.slot.has_value()) << at;
            if (!want.slot || !known->slot) continue;
            EXPECT_EQ(known->slot->key, want.slot->key) << at;
            EXPECT_EQ(known->slot->level_type, want.slot->level_type) << at;
            EXPECT_EQ(known->slot->level, want.slot->level) << at;
            EXPECT_EQ(known->slot->variable, want.slot->variable) << at;
            EXPECT_EQ(known->slot->grid_type, want.slot->grid_type) << at;
        }
    }
    return c;
}

// The decode of every file with header templates and without: the same values, keys, counts,
// reasons and notes, or the same error.
long compare_decodes(const std::vector<fs::path>& files, double lat, double lon) {
    DecodeOptions plain;
    plain.header_templates = false;
    const SiteDecoder templated(lat, lon), asking(lat, lon, plain);
    long n = 0;
    for (const auto& f : files) {
        FileDecodeResult a, b;
        std::string ea, eb;
        try {
            a = templated.decode_file(f);
        } catch (const Error& e) {
            ea = e.what();
        }
        try {
            b = asking.decode_file(f);
        } catch (const Error& e) {
            eb = e.what();
        }
        EXPECT_EQ(ea, eb) << f;
        EXPECT_EQ(a.n_messages, b.n_messages) << f;
        EXPECT_EQ(a.n_used, b.n_used) << f;
        EXPECT_EQ(a.skip_reasons, b.skip_reasons) << f;
        EXPECT_EQ(a.notes, b.notes) << f;
        EXPECT_EQ(a.values.size(), b.values.size()) << f;
        for (std::size_t k = 0; k < a.values.size() && k < b.values.size(); ++k) {
            const FieldValue &x = a.values[k], &y = b.values[k];
            EXPECT_EQ(x.value, y.value) << f << " message " << x.message_index;
            EXPECT_EQ(x.key, y.key) << f << " message " << x.message_index;
            EXPECT_EQ(x.level_type, y.level_type);
            EXPECT_EQ(x.level, y.level);
            EXPECT_EQ(x.variable, y.variable);
            EXPECT_EQ(x.message_index, y.message_index);
            ++n;
        }
    }
    return n;
}

}  // namespace

TEST(HeaderTemplates, SynthArchivesOfBothEditionsGetEcCodesKeysAndValuesForEveryMessage) {
    test::TempDir dir;
    for (const std::string edition : {"1", "2"}) {
        const fs::path arch = dir / ("e" + edition);
        test::run_command(std::string(BDISP_BINARY) + " synth --out " + arch.string() + " --edition " + edition +
                          " --days 3 --levels opendata --steps-h 6,18,30 --run-hours 0,12 --analysis-hours 0,6,12,18"
                          " --seed 5 2>&1");
        const std::vector<fs::path> files = grib_files_under(arch);
        ASSERT_EQ(files.size(), 18u) << edition;
        const Counts c = compare_keys(files);
        // 6 forecast files of 3 steps and 12 analyses, 13 levels x 4 parameters each: every message
        // is of a template, and each template (parameter, forecast or analysis) is known after its
        // first message.
        EXPECT_EQ(c.n_messages, (6 * 3 + 12) * 52) << edition;
        EXPECT_EQ(c.n_templated, c.n_messages) << edition;
        EXPECT_EQ(c.n_found, c.n_templated) << edition;
        // One kind per parameter and kind of run (u, v, t, z; analyses and forecasts): a column's
        // 13 pressure levels are one kind, its level taken from each message's bytes.
        EXPECT_EQ(c.n_kinds, 4u * 2u) << edition;
        EXPECT_EQ(compare_decodes(files, 39.93, 9.70), c.n_messages) << edition;
    }
}

TEST(HeaderTemplates, EveryRealFileGetsEcCodesKeysAndTheValuesOfTheDecodeThatAsksEcCodes) {
    if (!fs::exists(test::realdata_dir())) GTEST_SKIP() << "no real GRIB folder " << test::realdata_dir();
    const std::vector<fs::path> files = grib_files_under(test::realdata_dir());
    const Counts c = compare_keys(files);
    EXPECT_GT(c.n_found, 500);  // GRIB1 and GRIB2 pressure and surface fields
    EXPECT_GT(compare_decodes(files, 39.93, 9.70), 1000);
}

TEST(HeaderTemplates, TheKeyLeavesOutTheDateStepAndPressureLevelAndKeepsTheParameterAndOtherLevels) {
    for (const char* sample : {"regular_ll_pl_grib2", "regular_ll_pl_grib1"}) {
        auto message = [&](long date, long time, long step, long level, long param,
                           const char* type_of_level = nullptr) {
            CodesHandle h(codes_grib_handle_new_from_samples(nullptr, sample));
            check(codes_set_long(h.get(), "paramId", param), "set", "", 0, "paramId");
            check(codes_set_long(h.get(), "dataDate", date), "set", "", 0, "dataDate");
            check(codes_set_long(h.get(), "dataTime", time), "set", "", 0, "dataTime");
            check(codes_set_long(h.get(), "stepUnits", 1), "set", "", 0, "stepUnits");
            check(codes_set_long(h.get(), "step", step), "set", "", 0, "step");
            if (type_of_level) {
                size_t len = std::strlen(type_of_level);
                check(codes_set_string(h.get(), "typeOfLevel", type_of_level, &len), "set", "", 0, "typeOfLevel");
            }
            check(codes_set_long(h.get(), "level", level), "set", "", 0, "level");
            const void* buf = nullptr;
            size_t size = 0;
            check(codes_get_message(h.get(), &buf, &size), "get", "", 0, "message");
            const auto* p = static_cast<const unsigned char*>(buf);
            return header_template(std::vector<unsigned char>(p, p + size));
        };
        const auto a = message(20070101, 0, 6, 500, 130), b = message(20241231, 1200, 66, 500, 130);
        const auto c = message(20070101, 0, 6, 850, 130), d = message(20070101, 0, 6, 500, 131);
        // On heights above the ground the level stays in the key (2 m and 10 m are other parameters
        // in ecCodes' tables: 2t, 10u).
        const auto e = message(20070101, 0, 6, 2, 130, "heightAboveGround");
        const auto f = message(20070101, 0, 6, 10, 130, "heightAboveGround");
        ASSERT_TRUE(a && b && c && d && e && f) << sample;
        EXPECT_EQ(a->key, b->key) << sample;
        EXPECT_EQ(a->key, c->key) << sample;  // one kind for the column of pressure levels
        EXPECT_NE(a->key, d->key) << sample;
        EXPECT_NE(e->key, f->key) << sample;
        EXPECT_FALSE(e->level.masked) << sample;
        EXPECT_EQ(b->data_date, 20241231) << sample;
        EXPECT_EQ(b->data_time, 1200) << sample;
        EXPECT_EQ(b->step_h, 66.0) << sample;
        // The level left out is the one set: 850 hPa (GRIB2 codes it in Pa with a scale factor,
        // GRIB1 in hPa).
        ASSERT_TRUE(c->level.masked) << sample;
        if (c->level.edition == 2)
            EXPECT_EQ(static_cast<double>(c->level.scaled_value) *
                          std::pow(10.0, -static_cast<double>(c->level.scale_factor)),
                      85000.0)
                << sample;
        else
            EXPECT_EQ(c->level.scaled_value, 850u) << sample;
    }
}
