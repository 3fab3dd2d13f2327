// bdisp ingest --sites: one read of each file for several sites, against separate runs of --site
// for each (the truth: the catalogs of the serial single-site command, compared by content).

#include "core/datetime.hpp"
#include "tests/cli/archive.hpp"
#include "tests/cli/site_content.hpp"
#include "tests/support/cli.hpp"

#include <gtest/gtest.h>

#include <fstream>

using namespace bdisp;

namespace {

namespace fs = std::filesystem;

const UtcSeconds t0 = 1577836800;  // 2020-01-01T00:00:00Z

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

struct SiteSpec {
    const char* name;
    const char* lat;
    const char* lon;
};
// Two sites inside the archive's grid (60N..0N, 0E..30E) and one north of it: every file fails
// for that one alone.
const SiteSpec sites[] = {{"arbatax", "40.5", "9.5"}, {"salto", "39.25", "8.75"}, {"kiruna", "67.9", "21.1"}};

fs::path write_sites(const fs::path& dir, const std::string& header = "name,lat_deg,lon_deg") {
    const fs::path p = dir / "sites.csv";
    std::ofstream out(p);
    out << header << "\n";
    for (const auto& s : sites) out << s.name << "," << s.lat << "," << s.lon << "\n";
    return p;
}

// Two days of files and one that is not GRIB (it fails for every site).
fs::path write_inputs(const fs::path& dir) {
    const fs::path a = dir / "archive";
    test::write_day_archive(a, 2, t0);
    std::ofstream(a / "broken.grib") << "not a GRIB file";
    return a;
}

}  // namespace

TEST(CliIngestSites, OneRunOfSeveralSitesEqualsSeparateRunsOfEachSiteByContent) {
    const fs::path dir = test::temp_dir("sites");
    const fs::path archive = write_inputs(dir);
    const auto multi = test::run_bdisp("ingest --db " + q(dir / "multi.sqlite") + " --sites " + q(write_sites(dir)) +
                                       " --no-progress " + q(archive));
    EXPECT_EQ(multi.exit_code, 1) << multi.err;  // the broken file, and kiruna outside the grid
    EXPECT_NE(multi.err.find("9 files for 3 sites"), std::string::npos) << multi.err;
    EXPECT_NE(multi.err.find("site 'kiruna': "), std::string::npos) << multi.err;

    std::vector<std::string> separate;
    for (const auto& s : sites) {
        const fs::path db = dir / (std::string(s.name) + ".sqlite");
        const auto r = test::run_bdisp("ingest --db " + q(db) + " --site " + s.name + " --lat-deg " + s.lat +
                                       " --lon-deg " + s.lon + " --no-progress " + q(archive));
        EXPECT_EQ(r.exit_code, 1) << r.err;
        for (auto& line : test::site_content_lines(db)) separate.push_back(std::move(line));
    }
    std::sort(separate.begin(), separate.end());
    const std::vector<std::string> one = test::site_content_lines(dir / "multi.sqlite");
    EXPECT_EQ(one, separate);
    // Not vacuous: both sites in the grid have their 8 profiles, each site its 9 sources.
    EXPECT_EQ(std::count_if(one.begin(), one.end(),
                            [](const std::string& l) { return l.rfind("profile | arbatax", 0) == 0; }),
              8);
    EXPECT_EQ(
        std::count_if(one.begin(), one.end(), [](const std::string& l) { return l.rfind("profile | salto", 0) == 0; }),
        8);
    EXPECT_EQ(
        std::count_if(one.begin(), one.end(), [](const std::string& l) { return l.rfind("source | kiruna", 0) == 0; }),
        9);

    // A second run skips every (file, site) that is ok and retries the failed ones.
    const auto again = test::run_bdisp("ingest --db " + q(dir / "multi.sqlite") + " --sites " + q(dir / "sites.csv") +
                                       " --no-progress " + q(archive));
    EXPECT_NE(again.err.find("16 skipped"), std::string::npos) << again.err;
    EXPECT_EQ(test::site_content_lines(dir / "multi.sqlite"), one);
}

TEST(CliIngestSites, LatAndLonHeadersAreAcceptedInAnyColumnOrder) {
    const fs::path dir = test::temp_dir("sites-latlon");
    const fs::path archive = dir / "archive";
    test::write_day_archive(archive, 1, t0);
    const fs::path csv = dir / "s.csv";
    std::ofstream(csv) << "lon,name,lat,height_m\n9.5,arbatax,40.5,0\n\n8.75,salto,39.25,10\n";
    const auto r = test::run_bdisp("ingest --db " + q(dir / "c.sqlite") + " --sites " + q(csv) + " " + q(archive));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const auto lines = test::site_content_lines(dir / "c.sqlite");
    EXPECT_NE(std::find(lines.begin(), lines.end(), "site | salto | 39.25 | 8.75"), lines.end());
}

TEST(CliIngestSites, ABadRowIsOneSentenceNamingTheFileAndLine) {
    const fs::path dir = test::temp_dir("sites-bad");
    const fs::path archive = dir / "archive";
    test::write_day_archive(archive, 1, t0);
    struct Case {
        std::string text, expected;
    };
    for (const Case& c :
         {Case{"name,lat_deg,lon_deg\na,40,9\nb,north,9\n", "line 3: the latitude 'north' is not a number"},
          Case{"name,lat_deg,lon_deg\na,40,9\nb,95,9\n", "line 3: the latitude 95 is outside -90..90 degrees"},
          Case{"name,lat_deg\na,40\n", "line 1: the header lacks the column lon_deg"},
          Case{"name,lat,lon\na,40,9\na,41,9\n", "line 3: the site 'a' is also on line 2"},
          Case{"name,lat,lon\na,40\n", "line 2: it has 2 cells, no longitude"},
          Case{"name,lat,lon\n", "has a header but no site"}}) {
        const fs::path csv = dir / "sites.csv";
        std::ofstream(csv) << c.text;
        const auto r = test::run_bdisp("ingest --db " + q(dir / "c.sqlite") + " --sites " + q(csv) + " " + q(archive));
        EXPECT_EQ(r.exit_code, 1) << c.text;
        EXPECT_NE(r.err.find("bdisp ingest: the site list " + csv.string()), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(c.expected), std::string::npos) << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_FALSE(fs::exists(dir / "c.sqlite")) << "the catalog is not touched";
    }
}

TEST(CliIngestSites, SitesExcludesSiteAndOneOfThemIsRequired) {
    const auto both = test::run_bdisp("ingest --db x.sqlite --sites s.csv --site a x.grib");
    EXPECT_EQ(both.exit_code, 2);
    EXPECT_NE(both.err.find("--site"), std::string::npos) << both.err;
    const auto none = test::run_bdisp("ingest --db x.sqlite --lat-deg 40 --lon-deg 9 x.grib");
    EXPECT_EQ(none.exit_code, 2);
    EXPECT_NE(none.err.find("--site is required (or --sites with a CSV of sites)"), std::string::npos) << none.err;
}
