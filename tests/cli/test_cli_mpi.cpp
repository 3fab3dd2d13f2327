// bdisp under mpirun (docs/cluster.md): two ranks give the catalog of the serial run, by content
// (tests/cli/site_content.hpp says which columns are left out and why); only rank 0 speaks; an
// error on one rank ends all with exit 1. Skipped only where mpirun is absent (./run installs it).

#include "core/datetime.hpp"
#include "db/statement.hpp"
#include "tests/cli/archive.hpp"
#include "tests/cli/site_content.hpp"
#include "tests/support/cli.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>

using namespace bdisp;

namespace {

namespace fs = std::filesystem;

bool have_mpirun() { return std::system("command -v mpirun >/dev/null 2>&1") == 0; }

// As root (CI containers) OpenMPI needs --allow-run-as-root, and --oversubscribe to start more
// ranks than cores; -q leaves out OpenMPI's own banner after an MPI_Abort. Shared-memory single
// copy (CMA) needs ptrace rights that containers often lack.
test::CliResult mpirun(int n_ranks, const std::string& args) {
    return test::run_bdisp(args, "OMPI_MCA_btl_vader_single_copy_mechanism=none mpirun -q -np " +
                                     std::to_string(n_ranks) + " --allow-run-as-root --oversubscribe ");
}

#define REQUIRE_MPIRUN() \
    if (!have_mpirun()) GTEST_SKIP() << "mpirun is not installed (./run installs openmpi-bin)"

}  // namespace

#if BDISP_MPI_BUILT

namespace {

const UtcSeconds t0 = 1577836800;  // 2020-01-01T00:00:00Z

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

long count(const std::string& text, const std::string& what) {
    long n = 0;
    for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
    return n;
}

// A folder `name` with `days` days of the test archive in DIR/archive.
struct Inputs {
    fs::path dir, archive;
    Inputs(const std::string& name, int days) : dir(test::temp_dir(name)), archive(dir / "archive") {
        test::write_day_archive(archive, days, t0);
    }
};

}  // namespace

TEST(CliIngestMpi, TwoRanksGiveTheCatalogOfTheSerialRunByContent) {
    REQUIRE_MPIRUN();
    const Inputs in("mpi-ingest", 3);
    const fs::path& dir = in.dir;
    const fs::path& archive = in.archive;
    std::ofstream(archive / "broken.grib") << "not a GRIB file";
    const std::string site = " --site arbatax --lat-deg 40.5 --lon-deg 9.5 --no-progress " + q(archive);
    const auto serial = test::run_bdisp("ingest --db " + q(dir / "serial.sqlite") + site);
    ASSERT_EQ(serial.exit_code, 1) << serial.err;  // the broken file
    const auto two = mpirun(2, "ingest --db " + q(dir / "two.sqlite") + site);
    EXPECT_EQ(two.exit_code, 1) << two.err;
    const auto lines = test::site_content_lines(dir / "two.sqlite");
    EXPECT_EQ(lines, test::site_content_lines(dir / "serial.sqlite"));
    EXPECT_EQ(
        std::count_if(lines.begin(), lines.end(), [](const std::string& l) { return l.rfind("profile", 0) == 0; }), 12);
    // Only rank 0 speaks: one summary, one sentence for the broken file.
    EXPECT_EQ(count(two.err, "bdisp ingest: 13 files: 12 ok, 1 failed"), 1) << two.err;
    EXPECT_EQ(count(two.err, "broken.grib"), count(serial.err, "broken.grib")) << two.err;

    // A second run skips on every rank what the catalog holds.
    const auto again = mpirun(2, "ingest --db " + q(dir / "two.sqlite") + site);
    EXPECT_NE(again.err.find("12 skipped"), std::string::npos) << again.err;
    EXPECT_EQ(test::site_content_lines(dir / "two.sqlite"), lines);
}

TEST(CliIngestMpi, SeveralSitesOnThreeRanksGiveTheSerialCatalog) {
    REQUIRE_MPIRUN();
    const Inputs in("mpi-sites", 2);
    const fs::path& dir = in.dir;
    const fs::path& archive = in.archive;
    const fs::path csv = dir / "sites.csv";
    std::ofstream(csv) << "name,lat_deg,lon_deg\narbatax,40.5,9.5\nsalto,39.25,8.75\n";
    const std::string args = " --sites " + q(csv) + " --no-progress --threads 1 " + q(archive);
    const auto serial = test::run_bdisp("ingest --db " + q(dir / "serial.sqlite") + args);
    ASSERT_EQ(serial.exit_code, 0) << serial.err;
    const auto three = mpirun(3, "ingest --db " + q(dir / "three.sqlite") + args);
    EXPECT_EQ(three.exit_code, 0) << three.err;
    EXPECT_EQ(test::site_content_lines(dir / "three.sqlite"), test::site_content_lines(dir / "serial.sqlite"));
}

TEST(CliIngestMpi, AnErrorOnRankZeroEndsEveryRankWithExitOneAndItsSentence) {
    REQUIRE_MPIRUN();
    const Inputs in("mpi-error", 1);
    const fs::path& dir = in.dir;
    const fs::path& archive = in.archive;
    const fs::path not_catalog = dir / "notes.txt";
    std::ofstream(not_catalog) << "this is not SQLite\n";
    // Rank 0 fails opening the catalog while rank 1 waits for it.
    const auto r = mpirun(2, "ingest --db " + q(not_catalog) + " --site a --lat-deg 40.5 --lon-deg 9.5 " + q(archive));
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_EQ(count(r.err, "\n"), 1) << "one sentence: " << r.err;
    EXPECT_EQ(r.err.rfind("bdisp ingest: " + not_catalog.string() + " is not a bdisp catalog", 0), 0) << r.err;
}

namespace {

// The rows of `sql` (ordered by their keys) of two catalogs: text columns equal, numbers within
// 1e-12 of the column's largest magnitude (the sums are added in another order, so the last bits
// may differ), blobs of doubles (the covariance) the same way.
void expect_same_numbers(const fs::path& a, const fs::path& b, const std::string& sql, int n_cols, int blob_col = -1) {
    auto read = [&](const fs::path& path) {
        db::Catalog cat(path, db::OpenMode::read_only);
        db::Statement st(cat.database(), sql);
        std::vector<std::vector<std::string>> text;
        std::vector<std::vector<std::vector<double>>> numbers;
        while (st.step()) {
            text.emplace_back();
            numbers.emplace_back();
            for (int c = 0; c < n_cols; ++c) {
                const std::string t = c == blob_col ? std::string() : st.column_text(c);
                std::vector<double> x;
                char* end = nullptr;
                const double v = std::strtod(t.c_str(), &end);
                if (c == blob_col) {
                    const auto blob = st.column_blob(c);
                    x.resize(blob.size() / sizeof(double));
                    std::memcpy(x.data(), blob.data(), x.size() * sizeof(double));
                    text.back().push_back("blob");
                } else if (!t.empty() && end == t.c_str() + t.size()) {
                    x.push_back(v);
                    text.back().push_back("number");
                } else {
                    text.back().push_back(t);
                }
                numbers.back().push_back(std::move(x));
            }
        }
        return std::make_pair(text, numbers);
    };
    const auto [ta, na] = read(a);
    const auto [tb, nb] = read(b);
    ASSERT_EQ(ta, tb) << sql;
    ASSERT_GT(ta.size(), 0U) << "no rows: " << sql;
    for (int c = 0; c < n_cols; ++c) {
        double scale = 0.0;
        for (const auto& row : na)
            for (double x : row[static_cast<std::size_t>(c)]) scale = std::max(scale, std::abs(x));
        double worst = 0.0;
        for (std::size_t r = 0; r < na.size(); ++r) {
            const auto& x = na[r][static_cast<std::size_t>(c)];
            const auto& y = nb[r][static_cast<std::size_t>(c)];
            ASSERT_EQ(x.size(), y.size());
            for (std::size_t k = 0; k < x.size(); ++k) worst = std::max(worst, std::abs(x[k] - y[k]));
        }
        EXPECT_LE(worst, 1e-12 * scale) << sql << ", column " << c << " (largest magnitude " << scale << ")";
    }
}

// A 16-day archive of steps `steps_h` ingested for arbatax into DIR/serial.sqlite, copied to
// DIR/two.sqlite; false (with the failure reported) when synth or ingest fails.
bool stats_catalogs(const fs::path& dir, const std::string& steps_h) {
    const auto synth = test::run_bdisp("synth --out " + q(dir / "arch") + " --days 16 --levels opendata --steps-h " +
                                       steps_h + " --seed 3");
    EXPECT_EQ(synth.exit_code, 0) << synth.err;
    const auto ingest =
        test::run_bdisp("ingest --db " + q(dir / "serial.sqlite") +
                        " --site arbatax --lat-deg 39.93 --lon-deg 9.70 --no-progress " + q(dir / "arch"));
    EXPECT_EQ(ingest.exit_code, 0) << ingest.err;
    if (synth.exit_code != 0 || ingest.exit_code != 0) return false;
    fs::copy_file(dir / "serial.sqlite", dir / "two.sqlite");
    return true;
}

}  // namespace

TEST(CliStatsMpi, TwoRanksFitWhatTheSerialRunFitsTo1e12) {
    REQUIRE_MPIRUN();
    const fs::path dir = test::temp_dir("mpi-stats");
    ASSERT_TRUE(stats_catalogs(dir, "6,18"));
    const std::string args =
        " --site arbatax --leads-h 6,18 --bootstrap 40 --min-pairs 5 --zmax-m 18000 --max-lag-m 6000";
    const auto serial = test::run_bdisp("stats --db " + q(dir / "serial.sqlite") + args);
    ASSERT_EQ(serial.exit_code, 0) << serial.err;
    const auto two = mpirun(2, "stats --db " + q(dir / "two.sqlite") + args);
    ASSERT_EQ(two.exit_code, 0) << two.err;
    EXPECT_EQ(two.out, serial.out) << "the same table on stdout, printed once";
    expect_same_numbers(dir / "serial.sqlite", dir / "two.sqlite",
                        "SELECT lead_h, variable, estimator, option_key, r0, z_m, r0_ci_lo, r0_ci_hi, z_ci_lo_m, "
                        "z_ci_hi_m, fit_rmse, n_pairs, from_time, to_time, n_bootstrap, n_bootstrap_failed, current "
                        "FROM error_models ORDER BY lead_h, variable, estimator",
                        17);
    expect_same_numbers(dir / "serial.sqlite", dir / "two.sqlite",
                        "SELECT m.lead_h, m.variable, m.estimator, a.lag_index, a.lag_m, a.r, a.n_products, a.r_fit "
                        "FROM acf a JOIN error_models m USING (model_id) ORDER BY 1, 2, 3, 4",
                        8);
    expect_same_numbers(dir / "serial.sqlite", dir / "two.sqlite",
                        "SELECT lead_h, variable, zmin_m, dz_m, n, n_pairs, matrix FROM covariances ORDER BY 1, 2", 7,
                        6);
    expect_same_numbers(dir / "serial.sqlite", dir / "two.sqlite",
                        "SELECT lead_h, variable, tau_h, tau_ci_lo_h, tau_ci_hi_h, fit_rmse, n_runs, from_time, "
                        "to_time, n_bootstrap, n_bootstrap_failed FROM temporal_models ORDER BY 1, 2",
                        11);
}

TEST(CliStatsMpi, MoreRanksThanLeadsSplitThePairsAndFitWhatTheSerialRunFitsTo1e12) {
    // Two leads on two ranks: each rank reads and accumulates its own lead (the test above). One
    // lead on two ranks: both read it, each accumulates every other pair, rank 0 merges.
    REQUIRE_MPIRUN();
    const fs::path dir = test::temp_dir("mpi-stats-pairs");
    ASSERT_TRUE(stats_catalogs(dir, "6"));
    const std::string args = " --site arbatax --leads-h 6 --bootstrap 40 --min-pairs 5 --zmax-m 18000 --max-lag-m 6000";
    const auto serial = test::run_bdisp("stats --db " + q(dir / "serial.sqlite") + args);
    ASSERT_EQ(serial.exit_code, 0) << serial.err;
    const auto two = mpirun(2, "stats --db " + q(dir / "two.sqlite") + args);
    ASSERT_EQ(two.exit_code, 0) << two.err;
    EXPECT_EQ(two.out, serial.out);
    expect_same_numbers(dir / "serial.sqlite", dir / "two.sqlite",
                        "SELECT lead_h, variable, estimator, r0, z_m, r0_ci_lo, r0_ci_hi, z_ci_lo_m, z_ci_hi_m, "
                        "fit_rmse, n_pairs FROM error_models ORDER BY lead_h, variable, estimator",
                        11);
}

#else

TEST(CliIngestMpi, ABuildWithoutMpiRefusesToRunAsSeveralRanks) {
    REQUIRE_MPIRUN();
    const auto r = mpirun(2, "ingest --db x.sqlite --site a --lat-deg 40 --lon-deg 9 x.grib");
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("this bdisp was built without MPI"), std::string::npos) << r.err;
}

#endif
