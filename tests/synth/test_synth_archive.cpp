// End-to-end: bdisp synth writes an archive; ecCodes reads it back. Truth comes from ecCodes
// itself (keys, values), from physics (hydrostatic and geostrophic consistency of the analysis),
// and from the errors the archive says it injected (errors.csv).

#include "core/constants.hpp"
#include "tests/support/cli.hpp"

#include <eccodes.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

namespace fs = std::filesystem;
using bdisp::test::run_bdisp;
using bdisp::test::temp_dir;

namespace {

struct Message {
    std::string type, short_name;
    long date = 0, time = 0, step = 0, level = 0, edition = 0;
    std::vector<double> values, lats, lons;
};

std::string get_string(codes_handle* h, const char* key) {
    char buf[128];
    std::size_t len = sizeof buf;
    if (codes_get_string(h, key, buf, &len) != CODES_SUCCESS) return "?";
    return buf;
}
long get_long(codes_handle* h, const char* key) {
    long v = -1;
    codes_get_long(h, key, &v);
    return v;
}

std::vector<Message> read_all(const fs::path& file, bool with_grid) {
    std::vector<Message> out;
    FILE* f = std::fopen(file.c_str(), "rb");
    if (!f) return out;
    int rc = 0;
    while (codes_handle* h = codes_handle_new_from_file(nullptr, f, PRODUCT_GRIB, &rc)) {
        Message m;
        m.type = get_string(h, "dataType");
        m.short_name = get_string(h, "shortName");
        m.date = get_long(h, "dataDate");
        m.time = get_long(h, "dataTime");
        m.step = get_long(h, "step");
        m.level = get_long(h, "level");
        m.edition = get_long(h, "edition");
        std::size_t n = 0;
        codes_get_size(h, "values", &n);
        m.values.resize(n);
        codes_get_double_array(h, "values", m.values.data(), &n);
        if (with_grid) {
            m.lats.resize(n);
            m.lons.resize(n);
            std::vector<double> v(n);
            codes_grib_get_data(h, m.lats.data(), m.lons.data(), v.data());
        }
        codes_handle_delete(h);
        out.push_back(std::move(m));
    }
    std::fclose(f);
    return out;
}

std::vector<Message> read_dir(const fs::path& dir, bool with_grid = false) {
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.is_regular_file() && e.path().extension() == ".grib") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    std::vector<Message> all;
    for (const auto& f : files) {
        auto m = read_all(f, with_grid);
        all.insert(all.end(), m.begin(), m.end());
    }
    return all;
}

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// Index of the grid point at (lat, lon) (the site is put on a grid point in these tests).
std::size_t point_index(const Message& m, double lat, double lon) {
    for (std::size_t i = 0; i < m.lats.size(); ++i)
        if (std::abs(m.lats[i] - lat) < 1e-6 && std::abs(m.lons[i] - lon) < 1e-6) return i;
    ADD_FAILURE() << "no grid point at " << lat << "," << lon;
    return 0;
}

const std::vector<long> levels_37{1,   2,   3,   5,   7,   10,  20,  30,  50,  70,  100, 125, 150,
                                  175, 200, 225, 250, 300, 350, 400, 450, 500, 550, 600, 650, 700,
                                  750, 775, 800, 825, 850, 875, 900, 925, 950, 975, 1000};

}  // namespace

class SynthArchive : public ::testing::TestWithParam<int> {};

TEST_P(SynthArchive, MessagesHaveTheKeysOfAMarsRetrieval) {
    const int edition = GetParam();
    const auto dir = temp_dir("synth-keys");
    const auto r = run_bdisp("synth --out '" + dir.string() + "' --days 1 --steps 6,18 --edition " +
                             std::to_string(edition) + " --lat 40 --lon 9.75 --area 41/9/39/10.5");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto msgs = read_dir(dir);
    // 4 analyses + 2 runs x 2 steps, 37 levels, 4 parameters.
    ASSERT_EQ(msgs.size(), (4u + 2u * 2u) * 37u * 4u);
    std::map<std::tuple<std::string, long, long>, std::set<std::pair<std::string, long>>> seen;
    for (const auto& m : msgs) {
        EXPECT_EQ(m.edition, edition);
        EXPECT_EQ(m.date, 20070101);
        EXPECT_EQ(m.values.size(), 9u * 7u);  // 1.5 x 2 degrees at 0.25
        if (m.type == "an")
            EXPECT_EQ(m.step, 0);
        else
            EXPECT_EQ(m.type, "fc");
        seen[{m.type, m.time, m.step}].insert({m.short_name, m.level});
    }
    for (long t : {0L, 600L, 1200L, 1800L}) EXPECT_EQ((seen[{"an", t, 0L}].size()), 148u) << t;
    for (long t : {0L, 1200L})
        for (long s : {6L, 18L}) EXPECT_EQ((seen[{"fc", t, s}].size()), 148u) << t << " " << s;
    for (long lev : levels_37)
        for (const char* p : {"z", "t", "u", "v"}) EXPECT_TRUE((seen[{"an", 0L, 0L}].count({p, lev}))) << p << lev;
}

TEST_P(SynthArchive, AnalysisIsHydrostaticAndGeostrophic) {
    const int edition = GetParam();
    const auto dir = temp_dir("synth-physics");
    const auto r = run_bdisp("synth --out '" + dir.string() + "' --days 1 --steps 6 --run-hours 0 --edition " +
                             std::to_string(edition) + " --lat 40 --lon 9.75 --area 41/9/39/10.5");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto msgs = read_all(dir / "an" / "an_20070101_00.grib", true);
    std::map<std::pair<std::string, long>, const Message*> by;
    for (const auto& m : msgs) by[{m.short_name, m.level}] = &m;
    const std::size_t site = point_index(*by[{"z", 500L}], 40.0, 9.75);
    constexpr double rd = bdisp::constants::r_air_j_kg_k;
    // Hypsometric equation between neighbouring levels: Phi2 - Phi1 = R Tmean ln(p1/p2), with
    // Tmean between the two level temperatures (within 1.5% for these layers).
    for (std::size_t i = 1; i < levels_37.size(); ++i) {
        const long p_top = levels_37[i - 1], p_bot = levels_37[i];
        const double dphi = by[{"z", p_top}]->values[site] - by[{"z", p_bot}]->values[site];
        const double t_mean = 0.5 * (by[{"t", p_top}]->values[site] + by[{"t", p_bot}]->values[site]);
        const double expected = rd * t_mean * std::log(static_cast<double>(p_bot) / p_top);
        EXPECT_NEAR(dphi / expected, 1.0, 0.015) << p_bot << "->" << p_top << " hPa";
    }
    // Geostrophic: u = -(1/f) dPhi/dy at the site, from a centred difference over 0.25 degrees.
    const double f = 2 * bdisp::constants::earth_omega_rad_s * std::sin(40.0 * bdisp::constants::deg_to_rad);
    for (long lev : {850L, 500L, 250L, 50L}) {
        const auto& z = *by[{"z", lev}];
        const double dy = 6371000.0 * 0.5 * bdisp::constants::deg_to_rad;
        const double dphidy = (z.values[point_index(z, 40.25, 9.75)] - z.values[point_index(z, 39.75, 9.75)]) / dy;
        const double u = by[{"u", lev}]->values[site];
        EXPECT_NEAR(-dphidy / f, u, 0.02 * std::abs(u) + 0.3) << lev;
    }
    // A winter jet near 250 hPa and a cold tropopause.
    EXPECT_GT((by[{"u", 250L}]->values[site]), 15.0);
    EXPECT_LT((by[{"t", 200L}]->values[site]), 225.0);
    EXPECT_GT((by[{"t", 1000L}]->values[site]), 265.0);
}

TEST_P(SynthArchive, RecoversTheInjectedPressureErrorAtFixedAltitude) {
    const int edition = GetParam();
    const auto dir = temp_dir("synth-dp");
    const auto r =
        run_bdisp("synth --out '" + dir.string() + "' --days 2 --steps 18 --run-hours 12 --edition " +
                  std::to_string(edition) + " --lat 40 --lon 9.75 --area 41/9/39/10.5 --dump-errors --bits 24");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // Forecast 2007-01-01 12 UTC + 18 h and the analysis valid 2007-01-02 06 UTC.
    const auto fc = read_all(dir / "fc" / "fc_20070101_12.grib", true);
    const auto an = read_all(dir / "an" / "an_20070102_06.grib", true);
    const std::size_t site = point_index(fc.front(), 40.0, 9.75);
    auto altitude = [&](const std::vector<Message>& ms, long lev) {
        for (const auto& m : ms)
            if (m.short_name == "z" && m.level == lev)
                return bdisp::geometric_from_geopotential_height_m(m.values[site] / bdisp::constants::g0_m_s2);
        ADD_FAILURE() << "no z at " << lev;
        return 0.0;
    };
    auto temperature = [&](const std::vector<Message>& ms, long lev) {
        for (const auto& m : ms)
            if (m.short_name == "t" && m.level == lev) return m.values[site];
        ADD_FAILURE() << "no t at " << lev;
        return 250.0;
    };
    // The injected errors, as the archive reports them.
    std::map<long, double> dp, z_an_m, z_fc_m;
    std::ifstream csv(dir / "errors.csv");
    std::string line;
    std::getline(csv, line);
    while (std::getline(csv, line)) {
        std::stringstream ss(line);
        std::vector<std::string> f;
        for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
        if (f[0] == "2007-01-01T12:00:00Z" && f[1] == "18") {
            dp[std::stol(f[2])] = std::stod(f[8]);
            z_an_m[std::stol(f[2])] = std::stod(f[3]);
            z_fc_m[std::stol(f[2])] = std::stod(f[4]);
        }
    }
    ASSERT_EQ(dp.size(), 37u);
    for (long lev : {925L, 700L, 500L, 250L, 100L, 30L, 10L}) {
        // p_fc at the analysis level's altitude, interpolating ln p linearly between forecast levels.
        const double z = altitude(an, lev);
        std::size_t k = 0;
        while (k + 1 < levels_37.size() && altitude(fc, levels_37[k + 1]) > z) ++k;  // levels_37 top first
        const long p_hi = levels_37[k], p_lo = levels_37[k + 1];
        const double z_hi = altitude(fc, p_hi), z_lo = altitude(fc, p_lo);
        ASSERT_TRUE(z <= z_hi && z >= z_lo) << lev;
        const double w = (z - z_lo) / (z_hi - z_lo);
        const double p_fc = std::exp((1 - w) * std::log(100.0 * p_lo) + w * std::log(100.0 * p_hi));
        const double recovered = p_fc - 100.0 * lev;
        // Interpolating ln p over the level's shift mixes in the neighbour level's error with the
        // weight w = shift / spacing: ln p_fc - ln p_an is dp_k / p_k at forecast level k, so the
        // recovered value is (1 - w) dp + w dp_o p / p_o. The tolerance adds that mixing term.
        const long other = p_hi == lev ? p_lo : p_hi;  // the bracketing forecast level that is not lev
        const double w_mix = std::abs(z_fc_m[lev] - z_an_m[lev]) / std::abs(z_fc_m[other] - z_fc_m[lev]);
        const double mix =
            w_mix * std::abs(dp[other] * static_cast<double>(lev) / static_cast<double>(other) - dp[lev]);
        // And ln p is linear in z only for an isothermal layer: d2 ln p/dz2 = (g0/R) d(1/T)/dz bounds
        // the interpolation error over the layer of depth D by w (1 - w) D (g0/R) |1/T1 - 1/T2| / 2, times p.
        const double depth = std::abs(z_fc_m[other] - z_fc_m[lev]);
        const double curvature =
            0.5 * w_mix * (1.0 - w_mix) * depth * bdisp::constants::g0_m_s2 / bdisp::constants::r_air_j_kg_k *
            std::abs(1.0 / temperature(an, lev) - 1.0 / temperature(an, other)) * 100.0 * static_cast<double>(lev);
        EXPECT_NEAR(recovered, dp[lev], 0.01 * std::abs(dp[lev]) + 0.05 + mix + curvature) << lev << " hPa";
    }
}

INSTANTIATE_TEST_SUITE_P(BothEditions, SynthArchive, ::testing::Values(1, 2));

TEST(SynthArchiveOptions, GeopotentialHeightIsGeopotentialOverG0) {
    const auto a = temp_dir("synth-z"), b = temp_dir("synth-gh");
    const std::string common = " --days 1 --steps 6 --run-hours 0 --analysis-hours 0 --area 41/9/39/10.5 --bits 24";
    ASSERT_EQ(run_bdisp("synth --out '" + a.string() + "'" + common).exit_code, 0);
    ASSERT_EQ(run_bdisp("synth --height-param gh --out '" + b.string() + "'" + common).exit_code, 0);
    const auto z = read_dir(a), gh = read_dir(b);
    ASSERT_EQ(z.size(), gh.size());
    int checked = 0;
    for (std::size_t i = 0; i < z.size(); ++i) {
        if (z[i].short_name != "z") continue;
        ASSERT_EQ(gh[i].short_name, "gh");
        for (std::size_t j = 0; j < z[i].values.size(); j += 7) {
            EXPECT_NEAR(gh[i].values[j], z[i].values[j] / bdisp::constants::g0_m_s2, 0.02);
            ++checked;
        }
    }
    EXPECT_GT(checked, 100);
}

TEST(SynthArchiveOptions, OpenDataLevelsAndReducedGaussianGrid) {
    const auto dir = temp_dir("synth-gg");
    const auto r =
        run_bdisp("synth --out '" + dir.string() +
                  "' --days 1 --steps 6 --run-hours 0 --analysis-hours 0 --levels opendata --grid reduced_gg "
                  "--gaussian-n 32 --edition 1");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto msgs = read_dir(dir, true);
    ASSERT_EQ(msgs.size(), 2u * 13u * 4u);
    std::set<long> levels;
    for (const auto& m : msgs) levels.insert(m.level);
    EXPECT_EQ(levels, (std::set<long>{50, 100, 150, 200, 250, 300, 400, 500, 600, 700, 850, 925, 1000}));
    // A global reduced Gaussian N32 grid: 32 latitudes per hemisphere, fewer points than 128 x 64.
    std::set<double> lats(msgs[0].lats.begin(), msgs[0].lats.end());
    EXPECT_EQ(lats.size(), 64u);
    EXPECT_LT(msgs[0].values.size(), 128u * 64u);
}

TEST(SynthArchiveOptions, SameSeedGivesByteIdenticalFilesOnAnyThreadCount) {
    const auto a = temp_dir("synth-det-a"), b = temp_dir("synth-det-b"), c = temp_dir("synth-det-c");
    const std::string common = " --days 2 --steps 6,18 --area 41/9/39/10.5 --layout mixed";
    ASSERT_EQ(run_bdisp("synth --seed 77 --threads 1 --out '" + a.string() + "'" + common).exit_code, 0);
    ASSERT_EQ(run_bdisp("synth --seed 77 --threads 2 --out '" + b.string() + "'" + common).exit_code, 0);
    ASSERT_EQ(run_bdisp("synth --threads 2 --seed 78 --out '" + c.string() + "'" + common).exit_code, 0);
    int n = 0;
    for (const auto& e : fs::directory_iterator(a)) {
        EXPECT_TRUE(slurp(e.path()) == slurp(b / e.path().filename())) << e.path();
        ++n;
    }
    EXPECT_EQ(n, 3);  // two day files and truth.json
    EXPECT_FALSE(slurp(a / "20070101.grib") == slurp(c / "20070101.grib"));
}

TEST(SynthArchiveOptions, PerParamLayoutSplitsEveryParameter) {
    const auto dir = temp_dir("synth-split");
    ASSERT_EQ(run_bdisp("synth --out '" + dir.string() +
                        "' --days 1 --steps 6 --run-hours 0 --analysis-hours 0 "
                        "--area 41/9/39/10.5 --layout per-param")
                  .exit_code,
              0);
    for (const char* p : {"z", "t", "u", "v"}) {
        const auto m = read_all(dir / "fc" / (std::string("fc_20070101_00_") + p + ".grib"), false);
        ASSERT_EQ(m.size(), 37u) << p;
        for (const auto& x : m) EXPECT_EQ(x.short_name, p);
    }
}
