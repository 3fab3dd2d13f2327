// The stats numerics on a real GRIB archive written by `bdisp synth` and decoded by ingest (no
// catalog): every lead and variable must give R0 within 15% and Z within 25% of truth.json (the
// issue's end-to-end criterion, which the CLI test repeats through the catalog). Decoding tens of
// thousands of messages takes a while (labelled `slow`: the sanitizer pass leaves it out);
// BDISP_SYNTH_DAYS sets the number of days (default 180).

#include "ingest/grib_decoder.hpp"
#include "ingest/profile_assembler.hpp"
#include "stats/exponential_fit.hpp"
#include "synth/archive_writer.hpp"

#include <gtest/gtest.h>

#include <fmt/core.h>

#include <stdlib.h>
#include <cstdlib>
#include <filesystem>
#include <map>

using namespace bdisp;
using namespace bdisp::stats;

TEST(StatsOnSynthArchive, RecoversTheInjectedModelsOfEveryLead) {
    const int days = std::getenv("BDISP_SYNTH_DAYS") ? std::atoi(std::getenv("BDISP_SYNTH_DAYS")) : 180;
    // A folder of its own (mkdtemp): other runs of this test on the machine must not share it.
    std::string pattern =
        (std::filesystem::temp_directory_path() / fmt::format("bdisp_stats_synth_{}_XXXXXX", days)).string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    const std::filesystem::path dir(pattern);
    synth::SynthOptions so;
    so.out_dir = dir;
    so.start = parse_iso8601("2007-01-01", "start");
    so.days = days;
    so.levels_hpa = synth::era5_levels_hpa();
    so.grid.north_deg = 40.5;
    so.grid.south_deg = 39.5;
    so.grid.west_deg = 9.25;
    so.grid.east_deg = 10.25;
    so.grid.step_deg = 0.25;
    so.steps_h = {6, 18, 30, 42, 54, 66};
    so.run_hours = {0};
    so.analysis_hours = {0, 6, 12, 18};
    so.truth = synth::ErrorTruth::defaults(so.steps_h);
    // Independent days, as the tolerances below assume (they are sampling errors of N independent
    // profiles); the time-correlated archives of synth's default, whose day-to-day correlation
    // widens them (docs/stats.md), are checked by the verify182 tests.
    so.truth.time.independent = true;
    synth::write_archive(so);

    ingest::SiteDecoder decoder(so.site_lat_deg, so.site_lon_deg);
    std::map<ProfileKey, std::vector<FieldValue>> by_key;
    for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
        if (entry.path().extension() != ".grib") continue;
        for (auto& v : decoder.decode_file(entry.path()).values) by_key[v.key].push_back(std::move(v));
    }
    std::vector<SiteProfile> forecasts, analyses;
    for (const auto& [key, values] : by_key) {
        auto r = ingest::assemble_profile(key, values);
        ASSERT_TRUE(r.complete()) << r.missing_text();
        (key.kind == ProfileKind::analysis ? analyses : forecasts).push_back(*r.profile);
    }
    std::filesystem::remove_all(dir);

    StatsOptions o;
    o.coverage_tolerance_m = 400.0;  // the 1000 hPa level moves with the weather around 110 m
    for (long lead : so.steps_h) {
        const auto pairing = match_pairs(forecasts, analyses, static_cast<double>(lead));
        ErrorAccumulator acc(o);
        for (const auto& p : pairing.pairs) acc.add(forecasts[p.forecast], analyses[p.analysis]);
        EXPECT_GE(acc.n_used(), days - 3) << "lead " << lead;  // the last forecasts may outrun the analyses
        for (auto est : {Estimator::levels, Estimator::grid})
            for (auto v : all_variables) {
                const auto& t = so.truth.find(static_cast<double>(lead), to_string(v));
                const auto m = fit_error_model(acc, v, est);
                fmt::print(
                    "lead {:>2} h {:<6} {}: R0 {:9.4g} (truth {:9.4g}, {:+6.1f}%)  Z {:6.0f} m (truth {:6.0f}, "
                    "{:+6.1f}%)  "
                    "CI R0 [{:.4g}, {:.4g}] Z [{:.0f}, {:.0f}]\n",
                    lead, to_string(est), to_string(v), m.r0, t.r0, 100 * (m.r0 / t.r0 - 1), m.z_m, t.z_m,
                    100 * (m.z_m / t.z_m - 1), m.r0_ci[0], m.r0_ci[1], m.z_ci_m[0], m.z_ci_m[1]);
                if (est == Estimator::levels) {
                    EXPECT_NEAR(m.r0, t.r0, 0.15 * t.r0) << "lead " << lead << " " << to_string(v);
                    EXPECT_NEAR(m.z_m, t.z_m, 0.25 * t.z_m) << "lead " << lead << " " << to_string(v);
                }
            }
    }
}
