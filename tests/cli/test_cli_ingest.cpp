// bdisp ingest and bdisp profiles, run as the real binary (BDISP_BINARY) on GRIB archives written
// here with ecCodes (tests/cli/archive.hpp: linear fields, so the truth at the site is the formula)
// and on the real files in ../shared/realdata (skipped when absent).

#include "core/constants.hpp"
#include "core/random.hpp"
#include "db/catalog.hpp"
#include "db/schema.hpp"
#include "ingest/grib_file.hpp"
#include "ingest/grib_scan.hpp"
#include "tests/cli/archive.hpp"
#include "tests/db/catalog_dump.hpp"
#include "tests/ingest/fixtures.hpp"
#include "tests/support/cli.hpp"  // CliResult

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

using namespace bdisp;
using bdisp::test::ArchiveField;
using bdisp::test::TempDir;

namespace {

namespace fs = std::filesystem;

constexpr double site_lat = 40.5;  // between grid points in both directions
constexpr double site_lon = 9.5;
const UtcSeconds t0 = 1577836800;  // 2020-01-01T00:00:00Z

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }
std::string q(const char* p) { return q(fs::path(p)); }

std::string ingest_args(const fs::path& db, const std::string& paths, const std::string& extra = "") {
    return "ingest --db " + q(db) + " --site arbatax --lat 40.5 --lon 9.5 " + extra + " " + paths;
}

std::vector<fs::path> write_archive(const fs::path& dir, int days) { return test::write_day_archive(dir, days, t0); }

std::string content(const fs::path& db) {
    db::Catalog cat(db, db::OpenMode::read_only);
    const std::string bad = test::catalog_invariant_violation(cat);
    EXPECT_EQ(bad, "");
    return test::catalog_content(cat);
}

/// Runs a shell command, capturing exit code, stdout and stderr. stderr goes to a file in a
/// folder made by mkdtemp (unique even when other test processes share /tmp).
test::CliResult run_shell(const std::string& cmd) {
    const TempDir tmp;
    const fs::path err = tmp / "err.txt";
    test::CliResult r;
    FILE* p = ::popen((cmd + " 2>" + q(err) + " </dev/null").c_str(), "r");
    if (p == nullptr) return r;
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) r.out.append(buf, n);
    const int status = ::pclose(p);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::ifstream in(err);
    std::stringstream ss;
    ss << in.rdbuf();
    r.err = ss.str();
    return r;
}

/// Runs `bdisp ARGS` (shell text).
test::CliResult run_bdisp(const std::string& args) { return run_shell(q(BDISP_BINARY) + " " + args); }

std::vector<std::string> lines(const std::string& text) {
    std::vector<std::string> out;
    std::istringstream in(text);
    for (std::string l; std::getline(in, l);) out.push_back(l);
    return out;
}

}  // namespace

TEST(CliIngest, HelpOfBothCommandsSaysTheUnits) {
    auto r = run_bdisp("ingest --help");
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_NE(r.out.find("degrees north"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("--analysis-from-step0"), std::string::npos);
    EXPECT_NE(r.out.find("EXIT STATUS"), std::string::npos);
    r = run_bdisp("profiles --help");
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_NE(r.out.find("hours"), std::string::npos) << r.out;
}

TEST(CliIngest, BadUsageExitsTwoNamingTheFlag) {
    TempDir dir;
    const auto db = dir / "cat.sqlite";
    auto r = run_bdisp("ingest --site a --lat 1 --lon 2 x.grib");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--db"), std::string::npos) << r.err;
    r = run_bdisp(ingest_args(db, "x.grib").replace(0, 0, "") + " --lat 91");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--lat"), std::string::npos) << r.err;
    r = run_bdisp(ingest_args(db, "x.grib", "--interp cubic"));
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--interp"), std::string::npos) << r.err;
    r = run_bdisp("profiles --db " + q(db) + " --site a --from yesterday");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--from"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(db)) << "bad usage must not create the catalog";
}

TEST(CliIngest, ArchiveFolderGivesEveryProfileWithTheValuesAtTheSite) {
    TempDir dir;
    const auto files = write_archive(dir / "archive", 3);
    test::write_text(dir / "archive" / "README.txt", "not GRIB, not picked up\n");
    // An extensionless GRIB file is picked up too: the +6 h forecast of day 3.
    test::write_archive_file(dir / "archive" / "day2" / "fc06-extensionless",
                             test::profile_fields("fc", t0 + 3 * 86400, 6));
    const auto db = dir / "cat.sqlite";
    auto r = run_bdisp(ingest_args(db, q(dir / "archive")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("13 files: 13 ok, 0 failed, 0 skipped (unchanged); 260 messages; 13 profiles stored, 0 "
                         "incomplete"),
              std::string::npos)
        << r.err;
    EXPECT_EQ(r.err.find('\r'), std::string::npos) << "no progress when stderr is not a terminal";

    r = run_bdisp("profiles --db " + q(db) + " --site arbatax --format json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    ASSERT_EQ(j.size(), 13u);
    for (const auto& p : j) {
        ArchiveField f;
        f.kind = p["kind"];
        f.base_time = parse_iso8601(p["base_utc"].get<std::string>(), "base_utc");
        f.step_h = static_cast<long>(p["step_h"].get<double>());
        EXPECT_EQ(parse_iso8601(p["valid_utc"].get<std::string>(), "valid_utc"), f.base_time + f.step_h * 3600);
        ASSERT_EQ(p["levels"].size(), test::archive_levels_hpa.size());
        for (const auto& l : p["levels"]) {
            f.level_hpa = std::lround(l["pressure_pa"].get<double>() / 100.0);
            auto at_site = [&](const char* param) {
                f.param = param;
                return test::archive_value(f, site_lat, site_lon);
            };
            // 24-bit packing of a field spanning ~10 units over the grid: steps of ~1e-6.
            EXPECT_NEAR(l["temperature_k"].get<double>(), at_site("t"), 1e-4);
            EXPECT_NEAR(l["u_m_s"].get<double>(), at_site("u"), 1e-4);
            EXPECT_NEAR(l["v_m_s"].get<double>(), at_site("v"), 1e-4);
            // h = R H / (R - H), H = z / g0, R = 6356766 m (DESIGN.md, US Standard Atmosphere 1976).
            const double h_gpm = at_site("z") / 9.80665;
            EXPECT_NEAR(l["altitude_m"].get<double>(), 6356766.0 * h_gpm / (6356766.0 - h_gpm), 1e-3);
        }
    }
    // CSV: one row per level, filters by kind and step and valid time.
    r = run_bdisp("profiles --db " + q(db) + " --site arbatax --kind fc --step 12 --format csv");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto rows = lines(r.out);
    ASSERT_EQ(rows.size(), 1 + 3 * 5u);
    EXPECT_EQ(rows[0],
              "kind,base_utc,step_h,valid_utc,number,level_type,level,level_unit,pressure_pa,altitude_m,u_m_s,v_m_s,"
              "temperature_k");
    // The level column is the GRIB level as the archive's messages give it (hPa), bottom-up.
    for (std::size_t i = 0; i < test::archive_levels_hpa.size(); ++i)
        EXPECT_EQ(rows[1 + i].rfind(fmt::format("fc,2020-01-01T00:00:00Z,12,2020-01-01T12:00:00Z,0,isobaric,{},hPa,{},",
                                                test::archive_levels_hpa[i], test::archive_levels_hpa[i] * 100),
                                    0),
                  0u)
            << rows[1 + i];
    // What profiles writes, predict --profile reads, extended down to the launch at sea level as a
    // forecast's profiles are: T linear in altitude from the two lowest levels (docs/model.md).
    const auto profile_csv = dir / "fc12.csv";
    std::ofstream(profile_csv) << r.out;
    const auto traj = dir / "fc12-track.csv";
    const auto p = run_bdisp("predict --profile " + q(profile_csv) + " --balloon " +
                             q(fs::path(BDISP_SOURCE_DIR) / "samples" / "balloon-dtft1.json") +
                             " --launch 2020-01-01T12:00Z --launch-lat-deg 40.5 --launch-lon-deg 9.5 "
                             "--to-altitude-m 8000 --out " +
                             q(traj));
    ASSERT_EQ(p.exit_code, 0) << p.err;
    const auto track = lines(bdisp::test::slurp(traj));
    ASSERT_GT(track.size(), 10u);
    auto cell = [](const std::string& line, std::size_t col) {
        std::stringstream ss(line);
        std::string c;
        for (std::size_t i = 0; i <= col; ++i) std::getline(ss, c, ',');
        return std::stod(c);
    };
    auto level_cell = [&](std::size_t row, const char* name) {
        std::stringstream ss(rows[0]);
        std::string c;
        for (std::size_t i = 0; std::getline(ss, c, ','); ++i)
            if (c == name) return cell(rows[row], i);
        return std::nan("");
    };
    const double z1 = level_cell(1, "altitude_m"), z2 = level_cell(2, "altitude_m");
    const double t1 = level_cell(1, "temperature_k"), t2 = level_cell(2, "temperature_k");
    ASSERT_GT(z1, 0.0) << "the 1000 hPa level lies above the launch, so the profile must be extended";
    EXPECT_EQ(cell(track[1], 1), 0.0) << track[1];  // altitude_m of the launch row
    std::stringstream header(track[0]);
    std::size_t t_col = 0;
    for (std::string c; std::getline(header, c, ',') && c != "t_air_k";) ++t_col;
    EXPECT_NEAR(cell(track[1], t_col), t1 + (t2 - t1) / (z2 - z1) * (0.0 - z1), 1e-6) << track[1];
    r = run_bdisp("profiles --db " + q(db) +
                  " --site arbatax --kind an --from 2020-01-02 --to 2020-01-02T12:00 --format csv");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(lines(r.out).size(), 1 + 2 * 5u);
    r = run_bdisp("profiles --db " + q(db) + " --site kiruna");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("has no site 'kiruna' (its sites: arbatax)"), std::string::npos) << r.err;
}

TEST(CliIngest, SecondRunSkipsEveryFileAndChangesNothing) {
    TempDir dir;
    write_archive(dir / "a", 2);
    const auto db = dir / "cat.sqlite";
    ASSERT_EQ(run_bdisp(ingest_args(db, q(dir / "a"))).exit_code, 0);
    const std::string first = content(db);
    const auto r = run_bdisp(ingest_args(db, q(dir / "a")));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("8 files: 0 ok, 0 failed, 8 skipped (unchanged); 0 messages; 0 profiles stored"),
              std::string::npos)
        << r.err;
    EXPECT_EQ(content(db), first);
}

TEST(CliIngest, AChangedFileReplacesWhatItGave) {
    TempDir dir;
    const auto files = write_archive(dir / "a", 2);
    const auto db = dir / "cat.sqlite";
    ASSERT_EQ(run_bdisp(ingest_args(db, q(dir / "a"))).exit_code, 0);
    // day0/an00: rewritten 3 K warmer.
    test::write_archive_file(files[0], test::profile_fields("an", t0, 0), 3.0);
    auto r = run_bdisp(ingest_args(db, q(dir / "a")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("8 files: 1 ok, 0 failed, 7 skipped"), std::string::npos) << r.err;
    r = run_bdisp("profiles --db " + q(db) + " --site arbatax --kind an --to 2020-01-01 --format json");
    const auto j = nlohmann::json::parse(r.out);
    ASSERT_EQ(j.size(), 1u);
    ArchiveField f{"an", t0, 0, "t", 1000};
    EXPECT_NEAR(j[0]["levels"][0]["temperature_k"].get<double>(), test::archive_value(f, site_lat, site_lon, 3.0),
                1e-4);
    db::Catalog cat(db, db::OpenMode::read_only);
    const auto site = cat.require_site("arbatax");
    EXPECT_EQ(cat.sources(site.id).size(), 8u);
}

TEST(CliIngest, ASplitArchiveCompletesAProfileOnlyWithBothFilesInEitherOrder) {
    TempDir dir;
    const auto tuv = dir / "tuv.grib", z = dir / "z.grib";
    test::write_archive_file(tuv, test::profile_fields("an", t0, 0, {"t", "u", "v"}));
    test::write_archive_file(z, test::profile_fields("an", t0, 0, {"z"}));
    const auto db1 = dir / "one.sqlite", db2 = dir / "two.sqlite";

    auto r = run_bdisp(ingest_args(db1, q(tuv)));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("incomplete profile an 2020-01-01T00:00:00Z +0 h: missing z or gh at"), std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("0 profiles stored, 1 incomplete"), std::string::npos) << r.err;
    r = run_bdisp("profiles --db " + q(db1) + " --site arbatax --incomplete --format json");
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const auto inc = nlohmann::json::parse(r.out);
    ASSERT_EQ(inc.size(), 1u);
    EXPECT_EQ(inc[0]["base_utc"], "2020-01-01T00:00:00Z");
    EXPECT_EQ(inc[0]["missing"].get<std::string>().rfind("z or gh at 1000 hPa", 0), 0u) << inc[0]["missing"];
    r = run_bdisp(ingest_args(db1, q(z)));
    EXPECT_NE(r.err.find("1 profiles stored, 0 incomplete"), std::string::npos) << r.err;
    r = run_bdisp("profiles --db " + q(db1) + " --site arbatax --incomplete --format csv");
    EXPECT_EQ(r.out, "kind,base_utc,step_h,valid_utc,number,missing\n");

    ASSERT_EQ(run_bdisp(ingest_args(db2, q(z))).exit_code, 0);
    ASSERT_EQ(run_bdisp(ingest_args(db2, q(tuv))).exit_code, 0);
    EXPECT_EQ(content(db1), content(db2));
    r = run_bdisp("profiles --db " + q(db2) + " --site arbatax --format csv");
    EXPECT_EQ(lines(r.out).size(), 6u);
}

TEST(CliIngest, ConflictingValuesFailTheFileAndLeaveTheProfilesUnchanged) {
    TempDir dir;
    const auto good = dir / "a.grib", other = dir / "b.grib";
    test::write_archive_file(good, test::profile_fields("an", t0, 0));
    test::write_archive_file(other, test::profile_fields("an", t0, 0, {"t"}), 0.5);  // t 0.5 K off
    const auto db = dir / "cat.sqlite";
    ASSERT_EQ(run_bdisp(ingest_args(db, q(good))).exit_code, 0);
    const std::string before_profiles = run_bdisp("profiles --db " + q(db) + " --site arbatax --format csv").out;
    const auto r = run_bdisp(ingest_args(db, q(other)));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("disagree"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(good.string()), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(other.string()), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("1 files: 0 ok, 1 failed"), std::string::npos) << r.err;
    EXPECT_EQ(run_bdisp("profiles --db " + q(db) + " --site arbatax --format csv").out, before_profiles);
    db::Catalog cat(db, db::OpenMode::read_only);
    const auto src = cat.sources(cat.require_site("arbatax").id);
    EXPECT_EQ(src.at(other.string()).status, "failed");
    EXPECT_NE(src.at(other.string()).error_text.find("disagree"), std::string::npos);
    EXPECT_EQ(test::catalog_invariant_violation(cat), "");
}

TEST(CliIngest, BadFilesAreRecordedAsFailedAndTheOthersGoOn) {
    TempDir dir;
    write_archive(dir / "a", 1);
    test::write_text(dir / "a" / "notes.grib", "this is not GRIB at all\n");
    // A truncated message: the first half of a good file.
    test::write_archive_file(dir / "whole.grib2", test::profile_fields("fc", t0 + 86400, 6));
    {
        std::ifstream in(dir / "whole.grib2", std::ios::binary);
        std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        test::write_text(dir / "a" / "truncated.grib2", bytes.substr(0, bytes.size() / 2 + 37));
    }
    const auto db = dir / "cat.sqlite";
    const auto r = run_bdisp(ingest_args(db, q(dir / "a")));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("notes.grib"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("truncated.grib2"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("6 files: 4 ok, 2 failed, 0 skipped"), std::string::npos) << r.err;
    db::Catalog cat(db, db::OpenMode::read_only);
    const auto site = cat.require_site("arbatax");
    EXPECT_EQ(cat.count_profiles(site.id), 4);
    const auto src = cat.sources(site.id);
    const auto& bad = src.at((dir / "a" / "notes.grib").string());
    EXPECT_EQ(bad.status, "failed");
    EXPECT_FALSE(bad.error_text.empty());
    // Failed files are retried on the next run (and fail again), good ones skipped.
    const auto again = run_bdisp(ingest_args(db, q(dir / "a")));
    EXPECT_NE(again.err.find("6 files: 0 ok, 2 failed, 4 skipped"), std::string::npos) << again.err;
}

TEST(CliIngest, AnEmptyFolderIsAMessageAndExitOne) {
    TempDir dir;
    fs::create_directories(dir / "empty" / "sub");
    const auto db = dir / "cat.sqlite";
    auto r = run_bdisp(ingest_args(db, q(dir / "empty")));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("no GRIB files in the folder " + (dir / "empty").string()), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(db));
    r = run_bdisp(ingest_args(db, q(dir / "absent.grib")));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("absent.grib does not exist"), std::string::npos) << r.err;
}

TEST(CliIngest, ADatabaseThatIsNotACatalogIsOneClearError) {
    TempDir dir;
    test::write_archive_file(dir / "a.grib", test::profile_fields("an", t0, 0));
    const auto db = dir / "notes.sqlite";
    test::write_text(db, std::string(3000, 'n'));
    const auto r = run_bdisp(ingest_args(db, q(dir / "a.grib")));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_EQ(lines(r.err).size(), 1u) << r.err;
    EXPECT_NE(r.err.find(db.string() + " is not a bdisp catalog"), std::string::npos) << r.err;
    EXPECT_EQ(fs::file_size(db), 3000u);
}

TEST(CliIngest, AReadOnlyCatalogIsOneClearError) {
    TempDir dir;
    test::write_archive_file(dir / "a.grib", test::profile_fields("an", t0, 0));
    const auto db = dir / "cat.sqlite";
    ASSERT_EQ(run_bdisp(ingest_args(db, q(dir / "a.grib"))).exit_code, 0);
    test::write_archive_file(dir / "b.grib", test::profile_fields("an", t0 + 86400, 0));
    ASSERT_EQ(chmod(db.c_str(), 0444), 0);
    ASSERT_EQ(chmod(dir.path().c_str(), 0755), 0);
    // Root ignores file permissions: run as the unprivileged user 65534 then.
    const std::string prefix = geteuid() == 0 ? "setpriv --reuid=65534 --regid=65534 --clear-groups " : "";
    const auto r = run_shell(prefix + q(BDISP_BINARY) + " " + ingest_args(db, q(dir / "b.grib")));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_EQ(lines(r.err).size(), 1u) << r.err;
    EXPECT_NE(r.err.find(db.string() + " is read-only"), std::string::npos) << r.err;
    // Reading still works.
    EXPECT_EQ(run_shell(prefix + q(BDISP_BINARY) + " profiles --db " + q(db) + " --site arbatax").exit_code, 0);
}

TEST(CliIngest, ASiteIsBoundToItsPosition) {
    TempDir dir;
    test::write_archive_file(dir / "a.grib", test::profile_fields("an", t0, 0));
    const auto db = dir / "cat.sqlite";
    ASSERT_EQ(run_bdisp(ingest_args(db, q(dir / "a.grib"))).exit_code, 0);
    const auto r = run_bdisp("ingest --db " + q(db) + " --site arbatax --lat 41 --lon 9.5 " + q(dir / "a.grib"));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("site 'arbatax' is at lat 40.5 lon 9.5"), std::string::npos) << r.err;
}

TEST(CliIngest, ContentIsTheSameOnOneOrTwoThreads) {
    TempDir dir;
    write_archive(dir / "a", 3);
    const auto db1 = dir / "one.sqlite", db2 = dir / "two.sqlite";
    ASSERT_EQ(run_bdisp(ingest_args(db1, q(dir / "a"), "--threads 1")).exit_code, 0);
    ASSERT_EQ(run_bdisp(ingest_args(db2, q(dir / "a"), "--threads 2")).exit_code, 0);
    EXPECT_EQ(content(db1), content(db2));
}

// Two ingests writing one catalog at once: each transaction waits for the other (BEGIN IMMEDIATE
// with a busy timeout), both succeed, and the content is that of one run over both folders.
TEST(CliIngest, TwoConcurrentIngestsOfOneCatalogBothSucceed) {
    TempDir dir;
    write_archive(dir / "a", 3);
    write_archive(dir / "b", 3);
    // Same days in both folders would conflict only if the values differed; they are the same
    // fields, so the two runs also overlap in the profiles they complete.
    const auto shared = dir / "shared.sqlite", single = dir / "single.sqlite";
    const std::string cmd = "(" + q(BDISP_BINARY) + " " + ingest_args(shared, q(dir / "a")) + " 2>" + q(dir / "a.err") +
                            "; echo $? >" + q(dir / "a.rc") + ") & (" + q(BDISP_BINARY) + " " +
                            ingest_args(shared, q(dir / "b")) + " 2>" + q(dir / "b.err") + "; echo $? >" +
                            q(dir / "b.rc") + ") & wait";
    run_shell(cmd);
    auto read = [](const fs::path& p) {
        std::ifstream in(p);
        std::stringstream ss;
        ss << in.rdbuf();
        return ss.str();
    };
    EXPECT_EQ(read(dir / "a.rc"), "0\n") << read(dir / "a.err");
    EXPECT_EQ(read(dir / "b.rc"), "0\n") << read(dir / "b.err");
    ASSERT_EQ(run_bdisp(ingest_args(single, q(dir / "a") + " " + q(dir / "b"))).exit_code, 0);
    EXPECT_EQ(content(shared), content(single));
}

TEST(CliIngest, ProgressIsShownWhenAsked) {
    TempDir dir;
    write_archive(dir / "a", 1);
    const auto r = run_bdisp(ingest_args(dir / "cat.sqlite", q(dir / "a"), "--progress"));
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_NE(r.err.find("files 4/4"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("msg/s"), std::string::npos) << r.err;
}

// kill -9 at seeded random moments: after each kill the catalog passes PRAGMA integrity_check and
// the invariants of a committed state; re-running to the end gives the content of a clean run.
TEST(CliIngest, KilledRunsLeaveAConsistentCatalogAndResumeToTheCleanResult) {
    TempDir dir;
    write_archive(dir / "a", 15);  // 60 files
    const auto clean = dir / "clean.sqlite", killed = dir / "killed.sqlite";
    const auto t_start = std::chrono::steady_clock::now();
    ASSERT_EQ(run_bdisp(ingest_args(clean, q(dir / "a"))).exit_code, 0);
    const double clean_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

    Rng rng(20261212);
    int n_killed_mid_run = 0;
    for (int round = 0; round < 8; ++round) {
        const pid_t pid = fork();
        ASSERT_GE(pid, 0);
        if (pid == 0) {
            const std::string db = killed.string(), in = (dir / "a").string();
            freopen("/dev/null", "w", stderr);
            execl(BDISP_BINARY, "bdisp", "ingest", "--db", db.c_str(), "--site", "arbatax", "--lat", "40.5", "--lon",
                  "9.5", in.c_str(), static_cast<char*>(nullptr));
            _exit(127);
        }
        const double wait_s = rng.uniform() * clean_s * 0.6;
        std::this_thread::sleep_for(std::chrono::duration<double>(wait_s));
        kill(pid, SIGKILL);
        int status = 0;
        waitpid(pid, &status, 0);
        if (WIFSIGNALED(status)) ++n_killed_mid_run;
        if (!fs::exists(killed)) continue;  // killed before the catalog was created
        db::Catalog cat(killed, db::OpenMode::read_write);
        db::Statement ic(cat.database(), "PRAGMA integrity_check");
        ASSERT_TRUE(ic.step());
        EXPECT_EQ(ic.column_text(0), "ok") << "round " << round;
        EXPECT_EQ(test::catalog_invariant_violation(cat), "") << "round " << round;
    }
    EXPECT_GT(n_killed_mid_run, 0) << "no kill landed during a run: the archive is too small";
    const auto r = run_bdisp(ingest_args(killed, q(dir / "a")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(content(killed), content(clean));
}

TEST(CliIngest, RealAnalysesAndForecastsOfEarthkitFormProfiles) {
    const fs::path file = test::realdata("ecmwf__earthkit-data__pl_regular_ll.grib");
    if (!fs::exists(file)) GTEST_SKIP() << file << " is absent (../shared/realdata holds the real GRIB files)";
    TempDir dir;
    const auto db = dir / "cat.sqlite";
    const auto r = run_bdisp("ingest --db " + q(db) + " --site arbatax --lat 40 --lon 10 " + q(file));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // 240 messages: r, t, u, v, z on 6 levels at 8 (date, step) pairs; r is skipped.
    EXPECT_NE(r.err.find("1 files: 1 ok, 0 failed, 0 skipped (unchanged); 240 messages; 8 profiles stored"),
              std::string::npos)
        << r.err;
    const auto p = run_bdisp("profiles --db " + q(db) + " --site arbatax --format json");
    const auto j = nlohmann::json::parse(p.out);
    ASSERT_EQ(j.size(), 8u);
    for (const auto& prof : j) EXPECT_EQ(prof["levels"].size(), 6u);
}

// bdisp synth archives: the layouts (a file per base time, a file per day, split by parameter),
// editions, z or gh and grids differ; the profiles must not. 2 days x (4 analyses + 2 runs x 6
// steps) = 32 profiles, whatever the layout and the order the files are named in.
TEST(CliIngest, SynthArchivesGiveTheSameProfilesInEveryLayoutAndFileOrder) {
    TempDir dir;
    auto synth = [&](const std::string& name, const std::string& options) {
        const auto r = run_bdisp("synth --out " + q(dir / name) + " --days 2 --seed 7 " + options);
        EXPECT_EQ(r.exit_code, 0) << r.err;
    };
    synth("per-base", "--layout per-base");
    synth("per-param", "--layout per-param");
    synth("mixed", "--layout mixed");
    auto profiles_of = [&](const std::string& name, const std::string& paths) {
        const auto db = dir / (name + ".sqlite");
        const auto r = run_bdisp("ingest --db " + q(db) + " --site arbatax --lat 39.93 --lon 9.70 " + paths);
        EXPECT_EQ(r.exit_code, 0) << r.err;
        EXPECT_NE(r.err.find("32 profiles stored, 0 incomplete"), std::string::npos) << name << ": " << r.err;
        return run_bdisp("profiles --db " + q(db) + " --site arbatax --format csv").out;
    };
    const std::string per_base = profiles_of("per-base", q(dir / "per-base"));
    EXPECT_EQ(lines(per_base).size(), 1 + 32 * 37u) << "37 levels (era5)";
    EXPECT_EQ(profiles_of("per-param", q(dir / "per-param")), per_base);
    EXPECT_EQ(profiles_of("mixed", q(dir / "mixed")), per_base);
    // The split archive named file by file in reverse order, and in a seeded shuffle.
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(dir / "per-param"))
        if (e.is_regular_file() && e.path().extension() != ".json") files.push_back(e.path());
    std::sort(files.rbegin(), files.rend());
    std::string reversed;
    for (const auto& f : files) reversed += q(f) + " ";
    EXPECT_EQ(profiles_of("reversed", reversed), per_base);
    Rng rng(99);
    for (std::size_t i = files.size(); i > 1; --i) std::swap(files[i - 1], files[rng.next_u64() % i]);
    std::string shuffled;
    for (const auto& f : files) shuffled += q(f) + " ";
    EXPECT_EQ(profiles_of("shuffled", shuffled), per_base);
}

// Real files that must fail, each recorded with its error while the good file next to it is stored:
// spherical harmonics (the hint to retrieve on a grid) and a site outside the grid's area.
TEST(CliIngest, RealFilesThatCannotBeUsedAreRecordedAndTheRunGoesOn) {
    // As the catalog names them: absolute and lexically normal.
    auto real = [](const char* name) { return fs::absolute(test::realdata(name)).lexically_normal(); };
    const fs::path good = real("ecmwf__earthkit-data__pl_regular_ll.grib");
    const fs::path sh = real("ecmwf__cfgrib__spherical_harmonics.grib");
    const fs::path small = real("ecmwf__earthkit-data__ml_data.grib");  // 30N..30S
    for (const auto& f : {good, sh, small})
        if (!fs::exists(f)) GTEST_SKIP() << f << " is absent (../shared/realdata holds the real GRIB files)";
    TempDir dir;
    const auto db = dir / "cat.sqlite";
    const auto r = run_bdisp("ingest --db " + q(db) + " --site arbatax --lat 40 --lon 10 " + q(good) + " " + q(sh) +
                             " " + q(small));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find(sh.string() + ", message 1"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("grid=0.25/0.25"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("outside the area of the grid of " + small.string()), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("3 files: 1 ok, 2 failed, 0 skipped (unchanged)"), std::string::npos) << r.err;
    db::Catalog cat(db, db::OpenMode::read_only);
    const auto site = cat.require_site("arbatax");
    EXPECT_EQ(cat.count_profiles(site.id), 8);
    const auto src = cat.sources(site.id);
    EXPECT_EQ(src.at(sh.string()).status, "failed");
    EXPECT_NE(src.at(sh.string()).error_text.find("spherical harmonics"), std::string::npos);
    EXPECT_EQ(src.at(small.string()).status, "failed");
    EXPECT_EQ(src.at(good.string()).status, "ok");
}

// --- Hostile input (docs/robustness.md): each file decoded in a supervised worker process. ---

TEST(CliIngest, DevZeroEndsQuicklyWithNoGribMessageFound) {
    TempDir dir;
    const auto db = dir / "cat.sqlite";
    const auto r = run_bdisp(ingest_args(db, "/dev/zero"));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("/dev/zero is not a GRIB file: no GRIB message found in its first 1 MiB"), std::string::npos)
        << r.err;
}

TEST(CliIngest, AFileWhoseDecodingHangsStopsAfterTheTimeoutAndTheRunGoesOn) {
    // A named pipe nobody writes to: opening it blocks the worker for ever, a real hang.
    TempDir dir;
    write_archive(dir / "a", 1);
    const auto fifo = dir / "a" / "hang.grib";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const auto db = dir / "cat.sqlite";
    // Named explicitly: a folder walk takes regular files only.
    const auto r = run_bdisp(ingest_args(db, q(dir / "a") + " " + q(fifo), "--decode-timeout 5"));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("decoding " + fifo.string() + " stopped after 5 s (at message 1)"), std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("5 files: 4 ok, 1 failed, 0 skipped"), std::string::npos) << r.err;
    db::Catalog cat(db, db::OpenMode::read_only);
    const auto site = cat.require_site("arbatax");
    EXPECT_EQ(cat.count_profiles(site.id), 4);
    EXPECT_EQ(cat.sources(site.id).at(fifo.string()).status, "failed");
}

TEST(CliIngest, AWorkerKilledByASignalFailsItsFileNamingTheSignal) {
    // The worker blocked on a named pipe gets SIGSEGV from outside, as a crash inside ecCodes would.
    TempDir dir;
    write_archive(dir / "a", 1);
    const auto fifo = dir / "a" / "crash.grib";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const auto db = dir / "cat.sqlite";
    // The only worker (--threads 1) takes the files in path order: the pipe first, where it blocks.
    // Under AddressSanitizer (./run sanitize) ASan's SEGV handler would catch the signal and exit 1;
    // handle_segv=0 lets it kill the worker as in the normal build (other builds ignore ASAN_OPTIONS).
    test::write_text(dir / "kill.sh", "ASAN_OPTIONS=\"${ASAN_OPTIONS:+$ASAN_OPTIONS:}handle_segv=0\" " +
                                          q(BDISP_BINARY) + " " +
                                          ingest_args(db, q(dir / "a") + " " + q(fifo), "--threads 1") +
                                          " & pid=$!\n"
                                          "for i in $(seq 1200); do\n"
                                          "  w=$(pgrep -P $pid -f decode-worker)\n"
                                          // blocked opening the pipe (the kernel waits for a writer)
                                          "  [ -n \"$w\" ] && grep -q wait_for_partner /proc/$w/wchan && break\n"
                                          "  sleep 0.05\n"
                                          "done\n"
                                          "kill -SEGV $w\nwait $pid\n");
    const auto r = run_shell("bash " + q(dir / "kill.sh"));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("ecCodes crashed on message 1 of " + fifo.string() + " (signal 11, SIGSEGV)"),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("5 files: 4 ok, 1 failed, 0 skipped"), std::string::npos) << r.err;
    db::Catalog cat(db, db::OpenMode::read_only);
    EXPECT_EQ(cat.count_profiles(cat.require_site("arbatax").id), 4);
}

TEST(CliIngest, AFolderOfCorruptMutantsOfARealFileFailsEachWithItsSentenceAndStoresTheGoodFiles) {
    // The crash kinds of docs/robustness.md, made here from the first message of a real NCEP
    // file (and its first multi-field message), next to a good archive.
    const auto real = test::realdata("jswhit__pygrib__gfs.t12z.pgrbf120.2p5deg.grib2");
    if (!fs::exists(real)) GTEST_SKIP() << real << " is absent (../shared/realdata holds the real GRIB files)";
    using Bytes = std::vector<unsigned char>;
    Bytes first, multi;
    {
        std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(real.c_str(), "rb"), &std::fclose);
        ASSERT_TRUE(f);
        for (;;) {
            auto raw = ingest::read_raw_message(f.get(), ingest::GribFile::max_gap_bytes);
            ASSERT_EQ(raw.status, ingest::RawMessage::Status::message);
            if (first.empty()) first = raw.bytes;
            if (ingest::check_and_split_message(raw.bytes).size() > 1) {
                multi = raw.bytes;
                break;
            }
        }
    }
    ingest::CodesHandle h(codes_handle_new_from_message_copy(nullptr, first.data(), first.size()));
    ASSERT_TRUE(h);
    auto at = [&](const char* k) { return static_cast<std::size_t>(test::long_key(h.get(), k)); };
    TempDir dir;
    write_archive(dir / "a", 1);
    const fs::path bad = dir / "a" / "bad";
    fs::create_directories(bad);
    std::map<std::string, std::string> expected;  // file -> part of its sentence
    auto mutant = [&](const std::string& name, Bytes m, const std::string& sentence) {
        test::append_bytes(bad / name, m);
        expected[(bad / name).string()] = sentence;
    };
    {
        Bytes m = first;
        m.insert(m.end(), {0, 0, 0, 0, '7', '7', '7', '7'});
        test::put_be(m, 8, m.size(), 8);
        mutant("length_mismatch.grib2", m, "its end section 7777 is at byte");
    }
    {
        Bytes m = first;
        test::put_be(m, at("offsetSection4"), 0, 4);
        mutant("zero_section.grib2", m, "section 4 at byte");
    }
    {
        Bytes m = first;
        test::put_be(m, at("offsetSection3"), m.size() * 2, 4);
        mutant("grid_section_past_end.grib2", m, "past the end of the message");
    }
    {
        Bytes m = first;
        test::put_be(m, at("offsetSection3") + 30, test::long_key(h.get(), "Ni") + 3, 4);
        mutant("points.grib2", m, "data points but its grid is");
    }
    {
        Bytes m = first;
        m[at("offsetSection5") + 19] = 200;
        mutant("bits_per_value.grib2", m, "bits per value 200 is outside 0..64");
    }
    {
        Bytes m = first;
        m[at("offsetSection6") + 5] = 254;
        mutant("bitmap.grib2", m, "previously defined bitmap");
    }
    mutant("truncated.grib2", Bytes(first.begin(), first.begin() + static_cast<std::ptrdiff_t>(first.size() / 2)),
           "truncated GRIB message");
    {
        // A zero length in the second field of the multi-field message: the first field's
        // section 8 offset in its own (split) copy is where the second field starts.
        const auto fields = ingest::check_and_split_message(multi);
        ingest::CodesHandle h1(
            codes_handle_new_from_message_copy(nullptr, fields[0].bytes.data(), fields[0].bytes.size()));
        Bytes m = multi;
        test::put_be(m, static_cast<std::size_t>(test::long_key(h1.get(), "offsetSection8")), 0, 4);
        mutant("multi_field.grib2", m, "declares a length of 0 bytes");
    }
    mutant("zeros.grib", Bytes(std::size_t{3} << 19, 0), "no GRIB message found in its first 1 MiB");

    const auto db = dir / "cat.sqlite";
    const auto r = run_bdisp(ingest_args(db, q(dir / "a")));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find(fmt::format("{} files: 4 ok, {} failed, 0 skipped", 4 + expected.size(), expected.size())),
              std::string::npos)
        << r.err;
    db::Catalog cat(db, db::OpenMode::read_only);
    const auto site = cat.require_site("arbatax");
    EXPECT_EQ(cat.count_profiles(site.id), 4);
    const auto src = cat.sources(site.id);
    for (const auto& [file, sentence] : expected) {
        ASSERT_TRUE(src.count(file)) << file;
        EXPECT_EQ(src.at(file).status, "failed") << file;
        EXPECT_NE(src.at(file).error_text.find(sentence), std::string::npos) << file << ": " << src.at(file).error_text;
        EXPECT_NE(r.err.find(file), std::string::npos) << file;
    }
}

// --- Bad input as a new user meets it : a file that gives nothing says why (docs/ingest.md). ---

// hpa_and_pa.grib: t at 1 hPa, 10 Pa and 1 Pa; the 1 Pa field has a bitmap with no value at all
// (grib_ls: numberOfValues 0 of numberOfDataPoints 2664). Its message is named with the reason.
TEST(CliIngest, AMessageMissingAtTheSiteIsNamedWithItsReason) {
    const fs::path file = fs::absolute(test::realdata("ecmwf__cfgrib__hpa_and_pa.grib")).lexically_normal();
    if (!fs::exists(file)) GTEST_SKIP() << file << " is absent (../shared/realdata holds the real GRIB files)";
    TempDir dir;
    const auto r =
        run_bdisp("ingest --db " + q(dir / "cat.sqlite") + " --site arbatax --lat 39.93 --lon 9.70 " + q(file));
    // The two other values are stored; their profile waits for u, v and z (an incomplete profile).
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find(file.string() + ", message 3, t at 1 Pa, is not stored: its bitmap marks every grid point "
                                         "around the site missing (0 of the field's 2664 points have a value)"),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("3 messages; 0 profiles stored, 1 incomplete"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("u at 1 hPa, 10 Pa"), std::string::npos) << "the missing list names the Pa levels: " << r.err;
    // The worker process sends the note as the in-process decode makes it.
    const auto in_process = run_bdisp("ingest --no-isolation --db " + q(dir / "cat2.sqlite") +
                                      " --site arbatax --lat 39.93 --lon 9.70 " + q(file));
    EXPECT_EQ(in_process.exit_code, 0) << in_process.err;
    EXPECT_NE(in_process.err.find(file.string() + ", message 3, t at 1 Pa, is not stored"), std::string::npos)
        << in_process.err;
}

// The notes of a run (hostile GRIB, docs/robustness.md) stay with each file's sources row: the sqlite3 shell reads them
// from the catalog, and bdisp sources shows them in its table, CSV and JSON; an unchanged file skipped by the next run
// keeps them.
TEST(CliIngest, TheNotesOfAFileAreKeptInTheCatalogAndShownBySources) {
    const fs::path hpa = fs::absolute(test::realdata("ecmwf__cfgrib__hpa_and_pa.grib")).lexically_normal();
    const fs::path r_pl =
        fs::absolute(test::realdata("ecmwf__earthkit-data__r_2020-09-22T12-00-00_0.grib")).lexically_normal();
    for (const auto& f : {hpa, r_pl})
        if (!fs::exists(f)) GTEST_SKIP() << f << " is absent (../shared/realdata holds the real GRIB files)";
    TempDir dir;
    const fs::path db = dir / "cat.sqlite";
    const auto r =
        run_bdisp("ingest --db " + q(db) + " --site arbatax --lat 39.93 --lon 9.70 " + q(hpa) + " " + q(r_pl));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const std::string bitmap_note = hpa.string() +
                                    ", message 3, t at 1 Pa, is not stored: its bitmap marks every grid point "
                                    "around the site missing (0 of the field's 2664 points have a value)";
    const std::string r_note = r_pl.string() +
                               ": none of its 6 messages is a field bdisp uses (found: shortName r (6 "
                               "messages)); bdisp needs u, v, t and z or gh on pressure levels";
    EXPECT_NE(r.err.find(bitmap_note), std::string::npos) << r.err;

    // The sqlite3 shell, not bdisp, reads the column.
    auto sqlite = [&](const std::string& sql) {
        const auto r = bdisp::test::run_shell("sqlite3 -readonly " + q(db) + " \"" + sql + "\" 2>&1");
        EXPECT_EQ(r.exit_code, 0) << r.out;
        return r.out;
    };
    EXPECT_EQ(sqlite("PRAGMA user_version"), std::to_string(db::latest_schema_version()) + "\n");  // v4 or later
    EXPECT_EQ(sqlite("SELECT notes FROM sources WHERE path = '" + hpa.string() + "'"), bitmap_note + "\n");
    EXPECT_EQ(sqlite("SELECT notes FROM sources WHERE path = '" + r_pl.string() + "'").rfind(r_note, 0), 0u);

    const auto table = run_bdisp("sources --db " + q(db) + " --site arbatax");
    EXPECT_EQ(table.exit_code, 0) << table.err;
    EXPECT_NE(table.out.find("       note: " + bitmap_note + "\n"), std::string::npos) << table.out;
    EXPECT_NE(table.out.find("       note: " + r_note), std::string::npos) << table.out;
    const auto json = run_bdisp("sources --db " + q(db) + " --site arbatax --format json");
    ASSERT_EQ(json.exit_code, 0) << json.err;
    const auto rows = nlohmann::json::parse(json.out);
    ASSERT_EQ(rows.size(), 2u);
    for (const auto& row : rows) {
        ASSERT_EQ(row["notes"].size(), 1u) << row.dump();
        const std::string note = row["notes"][0];
        EXPECT_EQ(note.rfind(row["path"] == hpa.string() ? bitmap_note : r_note, 0), 0u) << note;
    }
    const auto csv = run_bdisp("sources --db " + q(db) + " --site arbatax --format csv");
    EXPECT_EQ(csv.out.rfind("path,status,size_bytes,n_messages,n_used,n_skipped,ingested_at,error,notes\n", 0), 0u)
        << csv.out;
    EXPECT_NE(csv.out.find(",\"" + bitmap_note + "\"\n"), std::string::npos) << csv.out;

    // A second run skips both files (unchanged) and says nothing new; the notes stay in the catalog.
    const auto again =
        run_bdisp("ingest --db " + q(db) + " --site arbatax --lat 39.93 --lon 9.70 " + q(hpa) + " " + q(r_pl));
    EXPECT_NE(again.err.find("2 skipped (unchanged)"), std::string::npos) << again.err;
    EXPECT_EQ(sqlite("SELECT count(*) FROM sources WHERE notes IS NOT NULL"), "2\n");
}

// Files of fields bdisp does not read (relative humidity, vertical velocity, 10 m wind) decode
// fine and give no value: each is named with what it holds and what bdisp needs; a run where
// that is every file stored nothing and exits 1; beside a usable file the run is ok.
TEST(CliIngest, AFileOfFieldsBdispDoesNotUseSaysWhatItFoundAndWhatIsNeeded) {
    auto real = [](const char* name) { return fs::absolute(test::realdata(name)).lexically_normal(); };
    const fs::path r_pl = real("ecmwf__earthkit-data__r_2020-09-22T12-00-00_0.grib");
    const fs::path w_pl = real("ecmwf__metview-python__oper_w_pl.grib");
    const fs::path u10 = real("ecmwf__metview-python__oper_10u_sfc.grib");
    const fs::path good = real("ecmwf__earthkit-data__pl_regular_ll.grib");
    for (const auto& f : {r_pl, w_pl, u10, good})
        if (!fs::exists(f)) GTEST_SKIP() << f << " is absent (../shared/realdata holds the real GRIB files)";
    TempDir dir;
    const std::string needs = "bdisp needs u, v, t and z or gh on pressure levels, or t, u, v, q on model levels";
    const std::vector<std::pair<fs::path, std::string>> cases{{r_pl,
                                                               "none of its 6 messages is a field bdisp uses "
                                                               "(found: shortName r (6 messages))"},
                                                              {w_pl,
                                                               "none of its 4 messages is a field bdisp uses "
                                                               "(found: shortName w (4 messages))"},
                                                              {u10,
                                                               "none of its 2 messages is a field bdisp uses "
                                                               "(found: shortName 10u (2 messages))"}};
    int k = 0;
    for (const auto& [file, found] : cases) {
        const auto r = run_bdisp("ingest --db " + q(dir / ("cat" + std::to_string(k++) + ".sqlite")) +
                                 " --site arbatax --lat 40 --lon 10 " + q(file));
        EXPECT_EQ(r.exit_code, 1) << r.err;
        EXPECT_NE(r.err.find(file.string() + ": " + found), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(needs), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("nothing was stored: no message of the 1 file decoded gave a value bdisp uses"),
                  std::string::npos)
            << r.err;
    }
    const auto both = run_bdisp("ingest --db " + q(dir / "both.sqlite") + " --site arbatax --lat 40 --lon 10 " +
                                q(r_pl) + " " + q(good));
    EXPECT_EQ(both.exit_code, 0) << both.err;
    EXPECT_NE(both.err.find(r_pl.string() + ": none of its 6 messages"), std::string::npos) << both.err;
    EXPECT_EQ(both.err.find("nothing was stored"), std::string::npos) << both.err;
    EXPECT_NE(both.err.find("8 profiles stored"), std::string::npos) << both.err;
}

// A folder's other files (a README, the truth.json of bdisp synth) are named once and left out.
TEST(CliIngest, AFolderWithOtherFilesNamesThemAndIngestsTheGribFiles) {
    TempDir dir;
    write_archive(dir / "a", 1);
    test::write_text(dir / "a" / "README.txt", "forecasts for the campaign\n");
    test::write_text(dir / "a" / "day0" / "truth.json", "{}\n");
    const auto r = run_bdisp(ingest_args(dir / "cat.sqlite", q(dir / "a")));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("skipped 2 files of the folder " + (dir / "a").string() + " that are not GRIB"),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find(": README.txt, day0/truth.json"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("4 files: 4 ok"), std::string::npos) << r.err;
}
