// bdisp sources: every file ingest saw, with its status and the stored error of a failed one.

#include "tests/support/cli.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

using bdisp::test::run_bdisp;
using bdisp::test::temp_dir;
namespace fs = std::filesystem;

TEST(CliSources, ListsTheOkFilesOfTheArchiveAndTheFailedOneWithItsError) {
    const auto dir = temp_dir("cli-sources");
    const auto arch = dir / "arch";
    const auto s = run_bdisp("synth --out '" + arch.string() + "' --days 2 --seed 7");
    ASSERT_EQ(s.exit_code, 0) << s.err;
    long n_grib = 0;
    for (const auto& e : fs::recursive_directory_iterator(arch))
        if (e.is_regular_file() && e.path().extension() != ".json") ++n_grib;
    ASSERT_GT(n_grib, 0);
    std::ofstream(arch / "broken.grib") << "GRIB but not really: a truncated header";
    const std::string db = (dir / "cat.sqlite").string();
    const auto ing = run_bdisp("ingest --db '" + db + "' --site arbatax --lat 39.93 --lon 9.70 --no-progress '" +
                               arch.string() + "'");
    ASSERT_NE(ing.exit_code, 2) << ing.err;
    const auto r = run_bdisp("sources --db '" + db + "' --site arbatax --format json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    long ok = 0, failed = 0;
    for (const auto& row : j) {
        if (row["status"] == "ok") {
            ++ok;
            EXPECT_GT(row["n_messages"].get<long>(), 0) << row.dump();
        } else {
            ++failed;
            EXPECT_EQ(fs::path(row["path"].get<std::string>()).filename(), "broken.grib");
            EXPECT_FALSE(row["error"].get<std::string>().empty());
        }
    }
    EXPECT_EQ(ok, n_grib);
    EXPECT_EQ(failed, 1);
    EXPECT_NE(r.err.find(": " + std::to_string(n_grib) + " ok, 1 failed"), std::string::npos) << r.err;
    const auto only_failed = run_bdisp("sources --db '" + db + "' --site arbatax --status failed --format csv");
    ASSERT_EQ(only_failed.exit_code, 0) << only_failed.err;
    EXPECT_NE(only_failed.out.find("broken.grib,failed,"), std::string::npos) << only_failed.out;
    const auto no_site = run_bdisp("sources --db '" + db + "' --site nowhere");
    EXPECT_EQ(no_site.exit_code, 1);
    EXPECT_NE(no_site.err.find("nowhere"), std::string::npos) << no_site.err;
}
