// Archives written by `bdisp synth` (the real binary), decoded file by file in shuffled order and
// assembled: every forecast and analysis profile at the site has the level altitudes synth
// injected (DIR/errors.csv, --dump-errors).

#include "ingest/grib_decoder.hpp"
#include "ingest/profile_assembler.hpp"
#include "tests/ingest/fixtures.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <sstream>

using namespace bdisp;
using namespace bdisp::ingest;

namespace {

struct ErrorRow {
    UtcSeconds base_time = 0;
    double step_h = 0, level_pa = 0, altitude_an_m = 0, altitude_fc_m = 0;
};

std::vector<ErrorRow> read_errors(const std::filesystem::path& path) {
    std::ifstream in(path);
    std::string line;
    std::getline(in, line);  // header
    std::vector<ErrorRow> rows;
    while (std::getline(in, line)) {
        std::stringstream ss(line);
        std::string f[9];
        for (auto& x : f) std::getline(ss, x, ',');
        rows.push_back({parse_iso8601(f[0], "errors.csv"), std::stod(f[1]), std::stod(f[2]) * 100.0, std::stod(f[3]),
                        std::stod(f[4])});
    }
    return rows;
}

struct Archive {
    std::map<ProfileKey, SiteProfile> profiles;
    std::vector<ErrorRow> errors;
    long n_files = 0;
};

Archive synth_and_decode(const test::TempDir& dir, const std::string& options) {
    const auto out = dir / "archive";
    test::run_command(std::string(BDISP_BINARY) + " synth --out " + out.string() +
                      " --days 1 --levels opendata --steps 6,18 --run-hours 0 --dump-errors " + options + " 2>&1");
    std::vector<std::filesystem::path> files;
    for (const auto& e : std::filesystem::recursive_directory_iterator(out))
        if (e.is_regular_file() && e.path().extension() == ".grib") files.push_back(e.path());
    std::mt19937 rng(7);
    std::shuffle(files.begin(), files.end(), rng);
    SiteDecoder dec(39.93, 9.70);
    std::vector<FieldValue> all;
    for (const auto& f : files) {
        auto r = dec.decode_file(f);
        EXPECT_EQ(r.n_skipped, 0) << f;
        all.insert(all.end(), r.values.begin(), r.values.end());
    }
    Archive a;
    a.n_files = static_cast<long>(files.size());
    for (const auto& [key, values] : group_by_key(all)) {
        auto r = assemble_profile(key, values);
        EXPECT_TRUE(r.complete()) << r.missing_text();
        if (r.profile) a.profiles.emplace(key, *r.profile);
    }
    a.errors = read_errors(out / "errors.csv");
    return a;
}

const ProfileLevel* level_at(const SiteProfile& p, double pressure_pa) {
    for (const auto& l : p.levels)
        if (std::fabs(l.pressure_pa - pressure_pa) < 1e-6) return &l;
    return nullptr;
}

// Compares every forecast level (and the analysis valid at the same time) with errors.csv.
void expect_altitudes(const Archive& a, double tolerance_m, const std::string& what) {
    ASSERT_FALSE(a.errors.empty()) << what;
    double worst = 0.0;
    for (const auto& e : a.errors) {
        ProfileKey fc{ProfileKind::forecast, e.base_time, e.step_h, 0};
        ProfileKey an{ProfileKind::analysis, fc.valid_time(), 0.0, 0};
        ASSERT_TRUE(a.profiles.count(fc)) << what << ": no forecast profile";
        ASSERT_TRUE(a.profiles.count(an)) << what << ": no analysis profile";
        const auto* lf = level_at(a.profiles.at(fc), e.level_pa);
        const auto* la = level_at(a.profiles.at(an), e.level_pa);
        ASSERT_TRUE(lf && la) << what << ": level " << e.level_pa;
        EXPECT_NEAR(lf->altitude_m, e.altitude_fc_m, tolerance_m) << what << " fc level " << e.level_pa;
        EXPECT_NEAR(la->altitude_m, e.altitude_an_m, tolerance_m) << what << " an level " << e.level_pa;
        worst =
            std::max({worst, std::fabs(lf->altitude_m - e.altitude_fc_m), std::fabs(la->altitude_m - e.altitude_an_m)});
    }
    std::cout << what << ": worst altitude difference " << worst << " m over " << a.errors.size() << " levels\n";
}

}  // namespace

// errors.csv prints altitudes to 1 mm; 16-bit packing of z over the 5-degree area resolves
// ~2000 m2/s2 / 65536 = 0.03 m2/s2 (3 mm), and bilinear interpolation of synth's geostrophic
// height field (linear in the east/north distances, i.e. in lon cos(lat) and lat) errs by less
// than a centimetre inside a 0.25-degree cell.
TEST(SynthArchive, RegularGridGrib1WithGeopotential) {
    test::TempDir dir;
    const auto a = synth_and_decode(dir, "--edition 1 --height-param z");
    EXPECT_EQ(a.profiles.size(), 4u + 2u);  // analyses 00, 06, 12, 18 and forecasts +6, +18
    expect_altitudes(a, 0.05, "GRIB1 z regular_ll");
}

TEST(SynthArchive, RegularGridGrib2WithGeopotentialHeightMixedLayout) {
    test::TempDir dir;
    const auto a = synth_and_decode(dir, "--edition 2 --height-param gh --layout mixed");
    EXPECT_EQ(a.profiles.size(), 6u);
    expect_altitudes(a, 0.05, "GRIB2 gh regular_ll mixed");
}

TEST(SynthArchive, SplitArchivesCompleteAcrossFiles) {
    test::TempDir dir;
    const auto a = synth_and_decode(dir, "--edition 2 --layout per-param");
    EXPECT_GT(a.n_files, 6);
    EXPECT_EQ(a.profiles.size(), 6u);
    expect_altitudes(a, 0.05, "GRIB2 z per-param");
}

// A global reduced Gaussian N48 grid (~1.9 degrees): inverse-distance weights over the 4 nearest
// points do not reproduce a sloping field. synth's height field slopes by f0 |V| ~ 1e-4 s-1 x
// 30 m/s = 3e-3 m2/s2 per metre; the 4 points lie ~100 km from the site, so the IDW error is of
// at most of order 3e-3 x 1e5 / g0 ~ 30 m at the jet level (the 4 points nearly balance, so
// much less: 4.3 m measured with seed 1); 15 m bounds it.
TEST(SynthArchive, ReducedGaussianGridWithinTheInverseDistanceError) {
    test::TempDir dir;
    const auto a = synth_and_decode(dir, "--edition 2 --grid reduced_gg --gaussian-n 48");
    EXPECT_EQ(a.profiles.size(), 6u);
    expect_altitudes(a, 15.0, "GRIB2 z reduced_gg N48");
}
