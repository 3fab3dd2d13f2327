// Hostile input on bdisp's own paths (docs/hostile.md), as users meet it: the real binary on
// inputs made at test time from the repository's samples, a small `bdisp synth` archive ingested
// into a real catalog, and the real GRIB files of ../shared/realdata. Each test names its item.

#include "../support/cli.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace fs = std::filesystem;
using bdisp::test::run_bdisp;
using bdisp::test::slurp;
using bdisp::test::temp_dir;

namespace {

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

const fs::path sample_balloon = fs::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json";

void write(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

// Every line of stderr is bdisp's own, prefixed "bdisp COMMAND:" (no raw ECCODES lines, no
// "internal error").
void expect_own_lines(const std::string& err, const std::string& command) {
    std::istringstream in(err);
    std::string line;
    while (std::getline(in, line)) {
        if (line.rfind("Try 'bdisp", 0) == 0) continue;  // the usage hint after a usage error
        EXPECT_EQ(line.rfind("bdisp " + command + ":", 0), 0u) << "a line not bdisp's own: " << line;
        EXPECT_EQ(line.find("internal error"), std::string::npos) << line;
    }
}

// One small archive (2 days, step 6 h) ingested once; tests copy the catalog.
class CliHostile : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        s_dir = new fs::path(temp_dir("cli-hostile"));
        const auto r = run_bdisp("synth --out " + q(archive()) +
                                 " --days 2 --start 2007-01-01 --run-hours 0 --analysis-hours 0,6,12,18 "
                                 "--area 41/9/39/10.5 --steps 6");
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const auto i = run_bdisp("ingest --db " + q(*s_dir / "base.sqlite") +
                                 " --site arbatax --lat 39.93 --lon 9.70 --no-progress " + q(archive()));
        ASSERT_EQ(i.exit_code, 0) << i.err;
    }
    static void TearDownTestSuite() { delete s_dir; }
    static fs::path archive() { return *s_dir / "archive"; }
    static fs::path catalog(const std::string& name) {
        const auto p = temp_dir("cli-hostile-" + name) / "cat.sqlite";
        fs::copy_file(*s_dir / "base.sqlite", p);
        return p;
    }
    static fs::path* s_dir;
};
fs::path* CliHostile::s_dir = nullptr;

}  // namespace

// Item 4: a two-row wind profile at 1e308 m/s hung predict; at 1e6 m/s it drifted to 80603N.
TEST(CliHostileItem4, AbsurdWindsAndTemperaturesAreRefusedNamingTheFileLineAndColumn) {
    const auto dir = temp_dir("hostile-4");
    for (const char* u : {"1e308", "1e6", "nan"}) {
        const auto wind = dir / "wind.csv";
        write(wind, std::string("altitude_m,u_m_s,v_m_s\n0,5,0\n30000,") + u + ",0\n");
        const auto r =
            run_bdisp("predict --balloon " + q(sample_balloon) + " --launch 2007-02-24T10:00Z --wind-profile " +
                      q(wind) + " --out " + q(dir / "t.csv") + " --overwrite");
        EXPECT_EQ(r.exit_code, 1) << u << ": " << r.err;
        EXPECT_NE(r.err.find("bdisp predict: " + wind.string() + ":3: 'u_m_s' is "), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("outside the physical range -200 to 200 m/s"), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(dir / "t.csv"));
        expect_own_lines(r.err, "predict");
    }
    const auto site = dir / "site.csv";
    write(site, "altitude_m,pressure_pa,temperature_k,u_m_s,v_m_s\n0,101325,288,1,1\n35000,574,1e4,1,1\n");
    const auto r = run_bdisp("predict --balloon " + q(sample_balloon) + " --launch 2007-02-24T10:00Z --profile " +
                             q(site) + " --out " + q(dir / "t.csv"));
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find(site.string() + ":3: 'temperature_k' is 10000 K, outside the physical range 100 to 350 K"),
              std::string::npos)
        << r.err;
}

// Item 5: the balloon JSON's absurd numbers, 1e999 among them.
TEST(CliHostileItem5, BalloonNumbersOutsideTheirRangesOrTooLargeForADoubleNameTheFileAndField) {
    const auto dir = temp_dir("hostile-5");
    const nlohmann::json sample = nlohmann::json::parse(slurp(sample_balloon));
    struct Case {
        std::string key, value, expect;
    };
    for (const Case& c :
         {Case{"design_volume_m3", "1e300", "'design_volume_m3' is 1e+300 m^3, outside the physical range"},
          Case{"film_mass_kg", "1e-300", "'film_mass_kg' is 1e-300 kg, outside the physical range"},
          Case{"gas_mass_kg", "1e300", "'gas_mass_kg' is 1e+300 kg, outside the physical range"},
          Case{"design_volume_m3", "1e999", "the field 'design_volume_m3' holds a number too large"}}) {
        std::string text = sample.dump(1);
        const std::string from = "\"" + c.key + "\": " + sample[c.key].dump();
        ASSERT_NE(text.find(from), std::string::npos) << from;
        text.replace(text.find(from), from.size(), "\"" + c.key + "\": " + c.value);
        const auto balloon = dir / "balloon.json";
        write(balloon, text);
        const auto r =
            run_bdisp("predict --balloon " + q(balloon) + " --launch 2007-02-24T10:00Z --out " + q(dir / "t.csv"));
        EXPECT_EQ(r.exit_code, 1) << r.err;
        EXPECT_NE(r.err.find("bdisp predict: " + balloon.string() + ": "), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
        EXPECT_EQ(r.err.find("nan"), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(dir / "t.csv"));
        expect_own_lines(r.err, "predict");
    }
}

// Item 6: random pages of a real catalog overwritten; SQLite's own command-line tool is the
// independent judge of which copies are damaged.
TEST_F(CliHostile, Item6DamagedCatalogIsRefusedBeforeAnyWriteAndCheckSaysSo) {
    const auto intact = catalog("intact");
    const auto ok = run_bdisp("check --db " + q(intact));
    EXPECT_EQ(ok.exit_code, 0) << ok.err;
    EXPECT_NE(ok.out.find("is sound"), std::string::npos) << ok.out;

    const bool have_sqlite3 = std::system("sqlite3 -version >/dev/null 2>&1") == 0;
    const auto page_size = 4096;  // the catalog's (SQLite's default)
    const auto n_pages = static_cast<long>(fs::file_size(intact) / page_size);
    ASSERT_GT(n_pages, 10);
    int n_damaged = 0;
    for (unsigned seed = 1; seed <= 4; ++seed) {
        const auto db = catalog("damaged-" + std::to_string(seed));
        std::mt19937 rng(seed);
        {
            std::fstream f(db, std::ios::in | std::ios::out | std::ios::binary);
            std::uniform_int_distribution<long> page(1, n_pages - 1);  // page 1 (the header) is left alone
            std::uniform_int_distribution<int> byte(0, 255);
            for (int k = 0; k < 3; ++k) {
                f.seekp(page(rng) * page_size);
                for (int i = 0; i < page_size; ++i) f.put(static_cast<char>(byte(rng)));
            }
        }
        bool damaged = true;
        if (have_sqlite3) {
            FILE* p = ::popen(("sqlite3 " + q(db) + " 'PRAGMA integrity_check' 2>&1").c_str(), "r");
            char line[256] = {};
            const bool got = p && std::fgets(line, sizeof line, p) != nullptr;
            if (p) ::pclose(p);
            damaged = !(got && std::string(line) == "ok\n");
        }
        const std::string before = slurp(db);
        const auto check = run_bdisp("check --db " + q(db));
        EXPECT_EQ(check.exit_code, damaged ? 1 : 0) << seed << ": " << check.err << check.out;
        if (!damaged) continue;
        ++n_damaged;
        EXPECT_NE(check.err.find("bdisp check: the catalog " + db.string() + " is damaged"), std::string::npos)
            << check.err;
        for (const std::string& args :
             {"profiles --db " + q(db) + " --site arbatax", "query --db " + q(db),
              "ingest --db " + q(db) + " --site arbatax --lat 39.93 --lon 9.70 " + q(archive() / "an")}) {
            const auto r = run_bdisp(args);
            const std::string command = args.substr(0, args.find(' '));
            EXPECT_EQ(r.exit_code, 1) << args << ": " << r.err;
            EXPECT_NE(r.err.find("bdisp " + command + ": the catalog " + db.string() + " is damaged"),
                      std::string::npos)
                << r.err;
            EXPECT_TRUE(r.out.empty() || command == "query") << r.out.substr(0, 200);
        }
        EXPECT_TRUE(slurp(db) == before) << "the damaged catalog was written to";
    }
    EXPECT_GE(n_damaged, 1);
}

// Item 7: filesystem failures as one sentence naming the path. Tests run as root, which reads
// any folder whatever its mode: the unreadable subfolder is read by bdisp run as user nobody
// (setpriv), the other failures are made with a path under a regular file.
TEST(CliHostileItem7, OutputsOnFilesAndUnreadableForecastFoldersNameThePath) {
    const auto dir = temp_dir("hostile-7");
    const auto file = dir / "a-file";
    write(file, "x");
    // Eq. (10) on a trajectory file (LinCov, the default, re-flies a balloon instead): the output
    // folder is checked before any input is read.
    auto d = run_bdisp("disperse --method eq10 --trajectory " + q(dir / "none.csv") + " --models " +
                       q(dir / "none.json") + " --lead 6 --out " + q(file));
    EXPECT_EQ(d.exit_code, 1) << d.err;
    EXPECT_NE(d.err.find("bdisp disperse: the output folder " + file.string() + " exists and is not a folder"),
              std::string::npos)
        << d.err;

    const auto s = run_bdisp("synth --out " + q(file / "archive") + " --days 1");
    EXPECT_EQ(s.exit_code, 1) << s.err;
    EXPECT_NE(s.err.find("bdisp synth: cannot create the output folder " + (file / "archive").string() + ": " +
                         file.string() + " is a file, not a folder"),
              std::string::npos)
        << s.err;
    expect_own_lines(s.err, "synth");

    // A forecast folder with an unreadable subfolder.
    const auto forecast = dir / "forecast";
    fs::create_directories(forecast / "locked");
    fs::copy_file(fs::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json", forecast / "x.json");
    std::string prefix;
    if (::geteuid() == 0) {
        if (std::system("setpriv --version >/dev/null 2>&1") != 0) GTEST_SKIP() << "root without setpriv";
        prefix = "setpriv --reuid=65534 --regid=65534 --clear-groups ";
        fs::permissions(dir, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                                 fs::perms::others_read | fs::perms::others_exec);
        fs::permissions(forecast, fs::perms::owner_all | fs::perms::others_read | fs::perms::others_exec);
    }
    fs::permissions(forecast / "locked", fs::perms::none);
    const auto p = run_bdisp("predict --balloon " + q(sample_balloon) + " --launch 2007-02-24T10:00Z --forecast " +
                                 q(forecast) + " --out /dev/null --overwrite",
                             prefix);
    fs::permissions(forecast / "locked", fs::perms::owner_all);
    EXPECT_EQ(p.exit_code, 1) << p.err;
    EXPECT_NE(
        p.err.find("bdisp predict: cannot read the folder " + (forecast / "locked").string() + ": Permission denied"),
        std::string::npos)
        << p.err;
}

// Item 8: the same situation, the same exit code.
TEST_F(CliHostile, Item8ExitCodesAgreeAndAFileSizeLimitIsAWriteErrorNotASignal) {
    const std::string site = " --site arbatax --lon 9.70 --no-progress " + q(archive() / "an");
    const auto db = temp_dir("hostile-8") / "new.sqlite";
    for (const std::string lat : {"nan", "inf", "95"}) {
        const auto r = run_bdisp("ingest --db " + q(db) + " --lat " + lat + site);
        EXPECT_EQ(r.exit_code, 2) << lat << ": " << r.err;
        EXPECT_NE(r.err.find("--lat"), std::string::npos) << r.err;
        expect_own_lines(r.err, "ingest");
    }
    const auto empty_site = run_bdisp("ingest --db " + q(db) + " --site '' --lat 39.93 --lon 9.70 " + q(archive()));
    EXPECT_EQ(empty_site.exit_code, 2) << empty_site.err;
    EXPECT_NE(empty_site.err.find("--site needs a value, not an empty string"), std::string::npos) << empty_site.err;
    EXPECT_FALSE(fs::exists(db)) << "a usage error created the catalog";

    // A catalog without error models: query exits 1 like plot, disperse and montecarlo.
    const auto cat = catalog("no-models");
    for (const std::string& args :
         {"query --db " + q(cat), "query --db " + q(cat) + " --lead 99",
          "plot acf --db " + q(cat) + " --site arbatax --lead 6 --out " + q(cat.parent_path() / "a.png")}) {
        const auto r = run_bdisp(args);
        EXPECT_EQ(r.exit_code, 1) << args << ": " << r.err;
        expect_own_lines(r.err, args.substr(0, args.find(' ')));
    }

    // ulimit -f 64 (32 KiB): the catalog outgrows it; bdisp reports the failed write, not SIGXFSZ.
    const auto limited = temp_dir("hostile-8-ulimit") / "cat.sqlite";
    const auto r = run_bdisp("ingest --db " + q(limited) + " --lat 39.93" + site, "ulimit -f 64; ");
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("bdisp ingest:"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(limited.string()), std::string::npos) << r.err;
}

// Item 9: messages in the project's words.
TEST_F(CliHostile, Item9FigureFolderAndCorruptGribMessagesAreOneSentenceWithEccodesAsDetail) {
    const auto cat = catalog("plot");
    const auto p = run_bdisp("plot acf --db " + q(cat) + " --site arbatax --lead 6 --out /nonexistent/a.png");
    EXPECT_EQ(p.exit_code, 1) << p.err;
    EXPECT_NE(p.err.find("bdisp plot: cannot write the figure /nonexistent/a.png: the folder /nonexistent does not "
                         "exist"),
              std::string::npos)
        << p.err;

    // Corrupt copies of real GRIB files: a section length set to 0xff (GRIB1) or to 0 (GRIB2,
    // which ecCodes repairs with a complaint), and a truncation inside the first message.
    const fs::path grib1 = bdisp::test::realdata_dir() / "ecmwf__cfgrib__hpa_and_pa.grib";
    const fs::path grib2 = bdisp::test::realdata_dir() / "ecmwf__cfgrib__regular_gg_ml_g2.grib";
    if (!fs::exists(grib1) || !fs::exists(grib2)) GTEST_SKIP() << "no real GRIB files in " << grib1.parent_path();
    const std::string bytes1 = slurp(grib1), bytes2 = slurp(grib2);
    const auto dir = temp_dir("hostile-9");
    struct Mutant {
        std::string name, bytes;
        int exit_code;
        std::string expect;
    };
    std::string bad_section1 = bytes1;
    bad_section1[8] = '\xff';  // GRIB1 section 1: its 3-byte length
    std::string zero_section1 = bytes2;
    for (int i = 16; i < 20; ++i) zero_section1[i] = '\0';  // GRIB2 section 1: its 4-byte length
    for (const Mutant& m :
         {Mutant{"bad-section.grib", bad_section1, 1,
                 "bad-section.grib, message 1: "},  // refused by bdisp's byte checks before ecCodes
          Mutant{"truncated.grib", bytes1.substr(0, 300), 1, "truncated.grib, message 1: truncated"},
          Mutant{"zero-section.grib", zero_section1, -1, "zero-section.grib"}}) {  // -1: refused or read
        const auto f = dir / m.name;
        write(f, m.bytes);
        const auto r = run_bdisp("ingest --db " + q(dir / (m.name + ".sqlite")) +
                                 " --site s --lat 39.93 --lon 9.70 --no-progress " + q(f));
        if (m.exit_code >= 0) {
            EXPECT_EQ(r.exit_code, m.exit_code) << m.name << ": " << r.err;
        }
        EXPECT_NE(r.err.find(m.expect), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(f.string()), std::string::npos) << r.err;
        expect_own_lines(r.err, "ingest");  // no raw ECCODES line
    }
}
