// ForecastLatticeSet: a window of launches decodes each forecast run it can use once, the others not
// at all, and every launch of a run shares one field. The archive's fields are linear in (lat, lon)
// (tests/cli/archive.hpp), so the bilinear lattice values have the formula as truth.

#include "core/datetime.hpp"
#include "core/error.hpp"
#include "forecast/forecast_profiles.hpp"
#include "tests/cli/archive.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

using namespace bdisp;
using namespace bdisp::model;
using namespace bdisp::forecast;
namespace fs = std::filesystem;

namespace {

const UtcSeconds day1 = parse_iso8601("2020-03-01T00:00Z", "test");
constexpr UtcSeconds hour = 3600;

// Three runs (day 1 00Z and 12Z, day 2 00Z), steps 0, 6, 12, 18 h, one file per run.
fs::path three_runs() {
    const fs::path dir = fs::temp_directory_path() / ("bdisp-lattice-set-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    for (UtcSeconds base : {day1, day1 + 12 * hour, day1 + 24 * hour}) {
        std::vector<test::ArchiveField> fields;
        for (long step : {0L, 6L, 12L, 18L}) {
            auto f = test::profile_fields("fc", base, step);
            fields.insert(fields.end(), f.begin(), f.end());
        }
        test::write_archive_file(dir / (format_iso8601(base).substr(0, 13) + ".grib2"), fields);
    }
    return dir;
}

const fs::path& archive() {
    static const fs::path dir = three_runs();
    return dir;
}

const double lat = 40.0, lon = 10.0;

double u_at_500(const ForecastLattice& l, std::size_t site, std::size_t step) {
    for (const auto& level : l.sites[site][step].levels)
        if (std::abs(level.pressure_pa - 50000.0) < 1e-6) return level.u_m_s;
    return NAN;
}

}  // namespace

TEST(ForecastLatticeSet, OneLaunchDecodesOnlyTheLatestRunBeforeIt) {
    const UtcSeconds launch = day1 + 15 * hour;
    const ForecastLatticeSet set = decode_forecast_lattices({archive()}, lat, lon, launch, launch, 0.0);
    ASSERT_EQ(set.runs(), std::vector<UtcSeconds>{day1 + 12 * hour});
    EXPECT_EQ(set.run_for(launch), day1 + 12 * hour);
    const ForecastLattice& l = set.lattice(day1 + 12 * hour);
    EXPECT_EQ(l.other_runs, (std::vector<UtcSeconds>{day1, day1 + 24 * hour}));
    // Only the run's own file (a third of the messages) was given ecCodes handles; the other runs were
    // passed over on their reference times.
    EXPECT_EQ(l.n_messages % 3, 0);
    EXPECT_EQ(l.n_messages_decoded, l.n_messages / 3);
    // The two files of the other runs were not read past their messages' headers: their reference times
    // are all other runs'.
    EXPECT_EQ(l.n_files, 3);
    EXPECT_EQ(l.n_files_read, 1);
    ASSERT_EQ(l.sites.size(), l.lats_deg.size() * l.lons_deg.size());
    EXPECT_EQ(l.n_sites_missing, 0);
    // Every lattice point, every step: the linear field at that point (16-bit packing: ~2e-3 m/s).
    for (std::size_t s = 0; s < l.sites.size(); s += 7) {
        ASSERT_EQ(l.sites[s].size(), 4u);
        for (std::size_t k = 0; k < 4; ++k) {
            const test::ArchiveField f{"fc", day1 + 12 * hour, static_cast<long>(6 * k), "u", 500};
            EXPECT_NEAR(u_at_500(l, s, k),
                        test::archive_value(f, l.lats_deg[s / l.lons_deg.size()], l.lons_deg[s % l.lons_deg.size()]),
                        5e-3);
        }
    }
    // load_forecast_lattice is this decode.
    const ForecastLattice direct = load_forecast_lattice({archive()}, lat, lon, launch, 0.0);
    EXPECT_EQ(direct.base_time, l.base_time);
    EXPECT_EQ(u_at_500(direct, 40, 2), u_at_500(l, 40, 2));
}

TEST(ForecastLatticeSet, AWindowDecodesEachRunItsLaunchesUseOnceAndSharesTheField) {
    // Launches from day 1 06Z to day 2 03Z: the 00Z run of day 1 (latest before 06Z), 12Z, day 2 00Z.
    const ForecastLatticeSet set =
        decode_forecast_lattices({archive()}, lat, lon, day1 + 6 * hour, day1 + 27 * hour, 0.0);
    EXPECT_EQ(set.runs(), (std::vector<UtcSeconds>{day1, day1 + 12 * hour, day1 + 24 * hour}));
    EXPECT_EQ(set.run_for(day1 + 11 * hour), day1);
    EXPECT_EQ(set.run_for(day1 + 12 * hour), day1 + 12 * hour);
    EXPECT_EQ(set.run_for(day1 + 26 * hour), day1 + 24 * hour);
    const auto a = set.field_for(day1 + 13 * hour), b = set.field_for(day1 + 20 * hour);
    EXPECT_EQ(a.get(), b.get());  // one field per run, whatever the number of launches
    EXPECT_NE(a.get(), set.field_for(day1 + 25 * hour).get());
    // A later window start drops the earlier runs as soon as a later run precedes it.
    const ForecastLatticeSet late =
        decode_forecast_lattices({archive()}, lat, lon, day1 + 25 * hour, day1 + 26 * hour, 0.0);
    EXPECT_EQ(late.runs(), std::vector<UtcSeconds>{day1 + 24 * hour});
    EXPECT_THROW(late.lattice(day1), DataError);
    EXPECT_EQ(set.lattice(day1).n_files_read, 3);
    EXPECT_EQ(late.lattice(day1 + 24 * hour).n_files_read, 1);
}

// A file that holds a run the window uses beside one it does not is read (its other run's messages passed
// over one by one); a file of only unused runs is not read past its headers, and the values are those of
// the archive of one file per run.
TEST(ForecastLatticeSet, AFileOfSeveralRunsIsReadWhereOneOfThemIsUsed) {
    const fs::path dir = fs::temp_directory_path() / ("bdisp-lattice-mixed-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    std::vector<test::ArchiveField> day1_runs, day2_run;
    for (UtcSeconds base : {day1, day1 + 12 * hour})
        for (long step : {0L, 6L, 12L, 18L}) {
            auto f = test::profile_fields("fc", base, step);
            day1_runs.insert(day1_runs.end(), f.begin(), f.end());
        }
    for (long step : {0L, 6L, 12L, 18L}) {
        auto f = test::profile_fields("fc", day1 + 24 * hour, step);
        day2_run.insert(day2_run.end(), f.begin(), f.end());
    }
    test::write_archive_file(dir / "day1.grib2", day1_runs);
    test::write_archive_file(dir / "day2.grib2", day2_run);
    const UtcSeconds launch = day1 + 15 * hour;
    const ForecastLattice mixed = load_forecast_lattice({dir}, lat, lon, launch, 0.0);
    const ForecastLattice per_run = load_forecast_lattice({archive()}, lat, lon, launch, 0.0);
    EXPECT_EQ(mixed.base_time, day1 + 12 * hour);
    EXPECT_EQ(mixed.n_files, 2);
    EXPECT_EQ(mixed.n_files_read, 1);  // day1.grib2; day2.grib2 holds only the later run
    EXPECT_EQ(mixed.n_messages, per_run.n_messages);
    EXPECT_EQ(mixed.n_messages_decoded, per_run.n_messages_decoded);
    EXPECT_EQ(mixed.other_runs, per_run.other_runs);
    ASSERT_EQ(mixed.sites.size(), per_run.sites.size());
    for (std::size_t s = 0; s < mixed.sites.size(); s += 5)
        for (std::size_t k = 0; k < mixed.sites[s].size(); ++k)
            EXPECT_EQ(u_at_500(mixed, s, k), u_at_500(per_run, s, k));
    fs::remove_all(dir);
}

// An analysis beside the forecasts, later than the run before the launch: its reference time is no
// forecast run's, so the pass over reference times cannot bound the runs by it; the decode falls back
// to every message and finds the same run and field as from the forecasts alone.
TEST(ForecastLatticeSet, AnAnalysisLaterThanTheRunBeforeTheLaunchDoesNotHideTheRun) {
    const fs::path dir = fs::temp_directory_path() / ("bdisp-lattice-an-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    for (const auto& f : fs::directory_iterator(archive())) fs::copy_file(f.path(), dir / f.path().filename());
    test::write_archive_file(dir / "an.grib2", test::profile_fields("an", day1 + 14 * hour, 0));
    const UtcSeconds launch = day1 + 15 * hour;
    const ForecastLattice with_analysis = load_forecast_lattice({dir}, lat, lon, launch, 0.0);
    const ForecastLattice forecasts_only = load_forecast_lattice({archive()}, lat, lon, launch, 0.0);
    EXPECT_EQ(with_analysis.base_time, day1 + 12 * hour);
    EXPECT_EQ(with_analysis.n_messages_decoded, with_analysis.n_messages);
    EXPECT_EQ(forecasts_only.n_messages_decoded, forecasts_only.n_messages / 3);
    EXPECT_EQ(with_analysis.n_files_read, 4);  // the fallback reads every file
    EXPECT_EQ(forecasts_only.n_files_read, 1);
    EXPECT_EQ(u_at_500(with_analysis, 40, 2), u_at_500(forecasts_only, 40, 2));
    fs::remove_all(dir);
}

TEST(ForecastLatticeSet, BaseRunAndUncoveredLaunchesAreClearErrors) {
    const ForecastLatticeSet base =
        decode_forecast_lattices({archive()}, lat, lon, day1 + 30 * hour, day1 + 30 * hour, 0.0, day1);
    EXPECT_EQ(base.runs(), std::vector<UtcSeconds>{day1});
    EXPECT_EQ(base.run_for(day1 + 30 * hour), day1);
    EXPECT_EQ(base.lattice(day1).n_files_read, 1);  // the base run's own file only
    try {
        (void)base.field_for(day1 + 30 * hour);  // steps 0..18 h: 30 h is beyond the 3 h margin
        FAIL() << "expected DataError";
    } catch (const DataError& e) {
        EXPECT_NE(std::string(e.what()).find("not covered"), std::string::npos) << e.what();
    }
    EXPECT_THROW(decode_forecast_lattices({archive()}, lat, lon, day1, day1, 0.0, day1 + 6 * hour), DataError);
    try {
        const ForecastLatticeSet early =
            decode_forecast_lattices({archive()}, lat, lon, day1 - 5 * hour, day1 - 5 * hour, 0.0);
        (void)early.run_for(day1 - 5 * hour);
        FAIL() << "expected DataError";
    } catch (const DataError& e) {
        EXPECT_NE(std::string(e.what()).find("issued after the launch"), std::string::npos) << e.what();
    }
}

// The site profile (predict --profile-only) reads only the file of the run before the launch, and with a
// base run only that run's file; the other runs still count among the others and their messages among
// those read.
TEST(ForecastProfiles, OnlyTheFileOfTheRunUsedIsReadPastItsHeaders) {
    const UtcSeconds launch = day1 + 15 * hour;
    const ForecastProfiles p = load_forecast_profiles({archive()}, lat, lon, launch, 0.0);
    EXPECT_EQ(p.base_time, day1 + 12 * hour);
    EXPECT_EQ(p.n_files, 3);
    EXPECT_EQ(p.n_files_read, 1);
    EXPECT_EQ(p.other_runs, (std::vector<UtcSeconds>{day1, day1 + 24 * hour}));
    const ForecastLattice l = load_forecast_lattice({archive()}, lat, lon, launch, 0.0);
    EXPECT_EQ(p.n_messages, l.n_messages);
    ASSERT_EQ(p.profiles.size(), 4u);
    const ForecastProfiles base = load_forecast_profiles({archive()}, lat, lon, day1 + 6 * hour, 0.0, day1);
    EXPECT_EQ(base.base_time, day1);
    EXPECT_EQ(base.n_files_read, 1);
    EXPECT_EQ(base.n_messages, l.n_messages);
}

// ForecastDecoding::scans: a second decode of the same files (a window's decode from an earlier run, or
// over a wider area) takes the first pass from the first decode and does not read the headers again. Shown
// by a file of an unused run made unreadable in between: the second decode with the scans kept never reads
// it; without them its first pass reads it, fails, and the decode that follows names the file.
TEST(ForecastLatticeSet, TheDecodesOfOneCommandReadTheFilesHeadersOnce) {
    const fs::path dir = fs::temp_directory_path() / ("bdisp-lattice-scans-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    for (const auto& f : fs::directory_iterator(archive())) fs::copy_file(f.path(), dir / f.path().filename());
    ForecastDecoding decoding;
    decoding.scans = make_reference_scans();
    const UtcSeconds launch = day1 + 15 * hour;
    const ForecastLattice first =
        load_forecast_lattice({dir}, lat, lon, launch, 0.0, std::nullopt, {}, 3.0 * 3600.0, decoding);
    const fs::path unused = dir / (format_iso8601(day1).substr(0, 13) + ".grib2");
    ASSERT_TRUE(fs::exists(unused));
    {
        std::ofstream out(unused, std::ios::binary | std::ios::trunc);
        out << "not a GRIB file";
    }
    const ForecastLattice again =
        load_forecast_lattice({dir}, lat, lon, launch, 0.0, std::nullopt, {}, 3.0 * 3600.0, decoding);
    EXPECT_EQ(again.base_time, first.base_time);
    EXPECT_EQ(again.n_messages, first.n_messages);
    EXPECT_EQ(again.n_files_read, 1);
    EXPECT_EQ(u_at_500(again, 40, 2), u_at_500(first, 40, 2));
    try {
        (void)load_forecast_lattice({dir}, lat, lon, launch, 0.0);
        ADD_FAILURE() << "a decode without the kept scans read the file again";
    } catch (const DataError& e) {
        EXPECT_NE(std::string(e.what()).find(unused.string()), std::string::npos) << e.what();
    }
    fs::remove_all(dir);
}

// A run's profiles are assembled on first use, or by assemble_all on several threads: the same lattices
// either way, bit for bit, and the field values the archive's formula.
TEST(ForecastLatticeSet, AssemblingEveryRunOnTwoThreadsGivesTheLatticesOfFirstUse) {
    const ForecastLatticeSet lazy =
        decode_forecast_lattices({archive()}, lat, lon, day1 + 6 * hour, day1 + 27 * hour, 0.0);
    const ForecastLatticeSet all =
        decode_forecast_lattices({archive()}, lat, lon, day1 + 6 * hour, day1 + 27 * hour, 0.0);
    all.assemble_all(2);
    ASSERT_EQ(all.runs().size(), 3u);
    for (const UtcSeconds run : all.runs()) {
        const ForecastLattice &a = all.lattice(run), &b = lazy.lattice(run);
        ASSERT_EQ(a.sites.size(), b.sites.size());
        EXPECT_EQ(a.n_sites_missing, b.n_sites_missing);
        for (std::size_t s = 0; s < a.sites.size(); ++s) {
            ASSERT_EQ(a.sites[s].size(), b.sites[s].size());
            for (std::size_t k = 0; k < a.sites[s].size(); ++k) {
                EXPECT_EQ(u_at_500(a, s, k), u_at_500(b, s, k));
                const test::ArchiveField f{"fc", run, static_cast<long>(6 * k), "u", 500};
                if (s % 11 == 0) {
                    EXPECT_NEAR(
                        u_at_500(a, s, k),
                        test::archive_value(f, a.lats_deg[s / a.lons_deg.size()], a.lons_deg[s % a.lons_deg.size()]),
                        5e-3);
                }
            }
        }
    }
}
