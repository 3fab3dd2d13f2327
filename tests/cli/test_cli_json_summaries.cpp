// `--format json` of ingest, stats, disperse and montecarlo: one JSON object on stdout with the keys
// of what each command writes (the run summary the catalog stores, summary.json, coverage.json),
// run on a small `bdisp synth` archive. The table stays the default.

#include "db/catalog.hpp"
#include "db/statement.hpp"
#include "tests/support/cli.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>

using bdisp::test::run_bdisp;
using bdisp::test::slurp;
using bdisp::test::temp_dir;
namespace fs = std::filesystem;

namespace {

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

// The summary the catalog stores for run `run_id`.
nlohmann::json stored_summary(const fs::path& db, std::int64_t run_id) {
    bdisp::db::Catalog c(db, bdisp::db::OpenMode::read_only);
    bdisp::db::Statement st(c.database(), "SELECT summary_json FROM runs WHERE run_id = ?");
    st.bind(1, static_cast<long long>(run_id));
    return st.step() ? nlohmann::json::parse(st.column_text(0)) : nlohmann::json();
}

// The GRIB files synth wrote (.grib and friends), counted here rather than by bdisp.
long grib_files_under(const fs::path& dir) {
    long n = 0;
    for (const auto& e : fs::recursive_directory_iterator(dir)) {
        const auto ext = e.path().extension().string();
        if (e.is_regular_file() && (ext == ".grib" || ext == ".grib1" || ext == ".grib2" || ext == ".grb")) ++n;
    }
    return n;
}

}  // namespace

TEST(CliJsonSummaries, IngestAndStatsPrintTheRunSummaryTheCatalogStores) {
    const auto dir = temp_dir("json-summaries");
    const auto archive = dir / "archive";
    ASSERT_EQ(run_bdisp("synth --out " + q(archive) +
                        " --days 8 --start 2007-01-01 --run-hours 0,12 --analysis-hours 0,6,12,18 "
                        "--bbox-deg 41/9/39/10.5 --steps-h 6,18")
                  .exit_code,
              0);
    const long n_files = grib_files_under(archive);
    ASSERT_GT(n_files, 0);
    const auto db = dir / "c.sqlite";
    const std::string ingest =
        "ingest --db " + q(db) + " --site arbatax --lat-deg 39.93 --lon-deg 9.70 --no-progress " + q(archive);
    const auto i = run_bdisp(ingest + " --format json");
    ASSERT_EQ(i.exit_code, 0) << i.err;
    const auto j = nlohmann::json::parse(i.out);  // stdout is the one object, nothing else
    EXPECT_EQ(j["files"], n_files);
    EXPECT_EQ(j["ok"], n_files);
    EXPECT_EQ(j["failed"], 0);
    EXPECT_EQ(j["site"], "arbatax");
    nlohmann::json without_run = j;
    without_run.erase("run");
    without_run.erase("site");
    EXPECT_EQ(without_run, stored_summary(db, j["run"].get<std::int64_t>()));
    // A second run skips every file; the default prints no JSON.
    const auto again = run_bdisp(ingest + " --format json");
    ASSERT_EQ(again.exit_code, 0) << again.err;
    EXPECT_EQ(nlohmann::json::parse(again.out)["skipped"], n_files);
    EXPECT_TRUE(run_bdisp(ingest).out.empty());
    EXPECT_EQ(run_bdisp(ingest + " --format yaml").exit_code, 2);

    const auto s = run_bdisp("stats --db " + q(db) + " --site arbatax --leads-h 6,18 --bootstrap 20 --format json");
    ASSERT_LE(s.exit_code, 1) << s.err;
    const auto sj = nlohmann::json::parse(s.out);
    EXPECT_EQ(sj["site"], "arbatax");
    ASSERT_EQ(sj["leads"].size(), 2u);
    EXPECT_EQ(sj["leads"][0]["lead_h"], 6.0);
    nlohmann::json stats_without = sj;
    stats_without.erase("run");
    stats_without.erase("site");
    EXPECT_EQ(stats_without, stored_summary(db, sj["run"].get<std::int64_t>()));
    // As many models as bdisp query lists for the run.
    const auto models = nlohmann::json::parse(run_bdisp("query --db " + q(db) + " --site arbatax --format json").out);
    EXPECT_EQ(sj["models_stored"].get<std::size_t>(), models.size());
    const auto table = run_bdisp("stats --db " + q(db) + " --site arbatax --leads-h 6 --bootstrap 20");
    EXPECT_NE(table.out.find("lead_h"), std::string::npos) << table.out;
}

namespace {

// Wind-only statistics (u and v alike, T and p negligible), as the disperse tests use them.
fs::path write_models(const fs::path& dir) {
    const fs::path f = dir / "models.json";
    std::ofstream(f) << R"({"models": [{"lead_h": 18, "variable": "u", "r0": 4.0, "z_m": 1700},
        {"lead_h": 18, "variable": "v", "r0": 4.0, "z_m": 1700},
        {"lead_h": 18, "variable": "t", "r0": 0.5, "z_m": 1300},
        {"lead_h": 18, "variable": "p", "r0": 150, "z_m": 3400}]})";
    return f;
}

}  // namespace

TEST(CliJsonSummaries, DisperseAndMonteCarloPrintTheirSummaryFile) {
    const auto dir = temp_dir("json-disperse");
    const std::string src = BDISP_SOURCE_DIR;
    const std::string common = " --models " + q(write_models(dir)) + " --lead-h 18 --balloon '" + src +
                               "/samples/balloon-dtft1.json' --launch 2007-02-24T10:00Z --wind-profile '" + src +
                               "/samples/wind-profile-arbatax.csv' --altitudes-m 10000,20000 --no-plots";
    const auto d = run_bdisp("disperse" + common + " --out " + q(dir / "d") + " --format json");
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const auto dj = nlohmann::json::parse(d.out);
    EXPECT_EQ(dj, nlohmann::json::parse(slurp(dir / "d" / "summary.json")));
    // The LinCov track is flown from --launch: its GeoJSON carries the time of every position, its
    // KML a gx:Track with as many <when>.
    const auto geo = nlohmann::json::parse(slurp(dir / "d" / "dispersion.geojson"));
    const auto& track = geo["features"][0];
    ASSERT_EQ(track["properties"]["times"].size(), track["geometry"]["coordinates"].size());
    EXPECT_EQ(track["properties"]["times"][0], "2007-02-24T10:00:00Z");
    const std::string kml = slurp(dir / "d" / "dispersion.kml");
    std::size_t n_when = 0;
    for (auto at = kml.find("<when>"); at != std::string::npos; at = kml.find("<when>", at + 1)) ++n_when;
    EXPECT_EQ(n_when, track["geometry"]["coordinates"].size());
    // Eq. (10) on predict's CSV: the launch comes from its time_utc column.
    const auto traj = dir / "t.csv";
    ASSERT_EQ(run_bdisp("predict --balloon '" + src + "/samples/balloon-dtft1.json' --launch 2007-02-24T10:00Z " +
                        "--wind-profile '" + src + "/samples/wind-profile-arbatax.csv' --out " + q(traj))
                  .exit_code,
              0);
    const auto e = run_bdisp("disperse --method eq10 --trajectory " + q(traj) + " --models " + q(dir / "models.json") +
                             " --lead-h 18 --altitudes-m 10000,20000 --no-plots --out " + q(dir / "e"));
    ASSERT_EQ(e.exit_code, 0) << e.err;
    const auto egeo = nlohmann::json::parse(slurp(dir / "e" / "dispersion.geojson"));
    ASSERT_EQ(egeo["features"][0]["properties"]["times"].size(), egeo["features"][0]["geometry"]["coordinates"].size());
    EXPECT_EQ(egeo["features"][0]["properties"]["times"][0], "2007-02-24T10:00:00Z");
    const auto table = run_bdisp("disperse" + common + " --out " + q(dir / "d2"));
    ASSERT_EQ(table.exit_code, 0) << table.err;
    EXPECT_NE(table.out.find("sigma_E"), std::string::npos) << table.out;

    const auto m = run_bdisp("montecarlo" + common + " --runs 20 --seed 3 --out " + q(dir / "m") + " --format json");
    ASSERT_EQ(m.exit_code, 0) << m.err;
    const auto mj = nlohmann::json::parse(m.out);
    EXPECT_EQ(mj, nlohmann::json::parse(slurp(dir / "m" / "coverage.json")));
    EXPECT_EQ(mj["runs"], 20);
    ASSERT_EQ(mj["rows"].size(), 2u);
    EXPECT_EQ(mj["rows"][0]["n_runs"], 20);
}
