// `bdisp predict`, run as a real process: exit codes, stderr, the CSV contract.

#include "core/constants.hpp"
#include "ingest/grib_decoder.hpp"
#include "ingest/profile_assembler.hpp"
#include "report/trajectory_writer.hpp"
#include "tests/support/cli.hpp"

#include <gtest/gtest.h>
#include <libxml/parser.h>
#include <libxml/tree.h>
#include <nlohmann/json.hpp>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Result {
    int code = -1;
    std::string output;  // stdout and stderr
};

Result run(const std::string& args) {
    const std::string cmd = std::string(BDISP_BINARY) + " " + args + " 2>&1";
    Result r;
    FILE* p = popen(cmd.c_str(), "r");
    if (p == nullptr) return r;
    std::array<char, 4096> buf{};
    while (fgets(buf.data(), buf.size(), p) != nullptr) r.output += buf.data();
    const int status = pclose(p);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

std::string sample(const char* name) { return (std::filesystem::path(BDISP_SOURCE_DIR) / "samples" / name).string(); }

std::filesystem::path temp(const char* name) {
    const auto dir = std::filesystem::temp_directory_path() / "bdisp-test-predict";
    std::filesystem::create_directories(dir);
    const auto p = dir / name;
    std::filesystem::remove(p);
    return p;
}

std::vector<std::vector<std::string>> read_csv(const std::filesystem::path& p, std::string& header) {
    std::ifstream in(p);
    std::getline(in, header);
    std::vector<std::vector<std::string>> rows;
    std::string line;
    while (std::getline(in, line)) {
        std::vector<std::string> cells;
        std::stringstream ss(line);
        std::string c;
        while (std::getline(ss, c, ',')) cells.push_back(c);
        if (!line.empty() && line.back() == ',') cells.push_back("");
        rows.push_back(cells);
    }
    return rows;
}

}  // namespace

TEST(CliPredict, HelpListsTheFlagsWithUnits) {
    const Result r = run("predict --help");
    EXPECT_EQ(r.code, 0);
    EXPECT_NE(r.output.find("--balloon"), std::string::npos);
    EXPECT_NE(r.output.find("--to-altitude"), std::string::npos);
    EXPECT_NE(r.output.find("m above sea level"), std::string::npos);
    EXPECT_NE(r.output.find("EXIT STATUS"), std::string::npos);
}

TEST(CliPredict, SampleBalloonOnTheStandardAtmosphereWithWindsFloatsAbove30Km) {
    const auto out = temp("dtft1.csv");
    const Result r = run("predict --balloon " + sample("balloon-dtft1.json") +
                         " --launch 2007-02-24T10:00Z --standard-atmosphere --wind-profile " +
                         sample("wind-profile-arbatax.csv") + " --out " + out.string());
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("reached float"), std::string::npos) << r.output;
    std::string header;
    const auto rows = read_csv(out, header);
    EXPECT_EQ(header, bdisp::report::trajectory_csv_header);
    ASSERT_GT(rows.size(), 100u);
    const auto& last = rows.back();
    ASSERT_EQ(last.size(), 17u);
    const double z = std::stod(last[1]), lon = std::stod(last[3]), t = std::stod(last[0]);
    EXPECT_GT(z, 30000.0);
    EXPECT_LT(z, 31000.0);
    EXPECT_GT(z / t, 4.0);
    EXPECT_GT(lon, 9.70);                // the westerlies carry it east
    EXPECT_FALSE(rows[50][13].empty());  // sensitivities written
    EXPECT_LT(std::stod(rows[50][13]), 0.0);
}

TEST(CliPredict, KmlAndGeoJsonCarryTheTrack) {
    const auto kml = temp("dtft1.kml");
    Result r = run("predict --balloon " + sample("balloon-dtft1.json") +
                   " --launch 2007-02-24T10:00Z --to-altitude 5000 --format kml --out " + kml.string());
    ASSERT_EQ(r.code, 0) << r.output;
    std::ifstream in(kml);
    std::stringstream ss;
    ss << in.rdbuf();
    EXPECT_NE(ss.str().find("<altitudeMode>absolute</altitudeMode>"), std::string::npos);
    const auto gj = temp("dtft1.geojson");
    r = run("predict --balloon " + sample("balloon-dtft1.json") +
            " --launch 2007-02-24T10:00Z --to-altitude 5000 --format geojson --out " + gj.string());
    ASSERT_EQ(r.code, 0) << r.output;
    std::ifstream in2(gj);
    std::stringstream ss2;
    ss2 << in2.rdbuf();
    EXPECT_NE(ss2.str().find("\"LineString\""), std::string::npos);
}

TEST(CliPredict, BadInputIsOneClearSentenceAndTheRightExitCode) {
    const auto out = temp("bad.csv");
    Result r = run("predict --balloon " + sample("balloon-dtft1.json") + " --launch 24/02/2007 --out " + out.string());
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("--launch"), std::string::npos) << r.output;
    r = run("predict --balloon /nonexistent.json --launch 2007-02-24T10:00Z --out " + out.string());
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("/nonexistent.json"), std::string::npos) << r.output;
    r = run("predict --balloon " + sample("balloon-dtft1.json") +
            " --launch 2007-02-24T10:00Z --sensitivity maybe --out " + out.string());
    EXPECT_EQ(r.code, 2) << r.output;
    r = run("predict --balloon " + sample("balloon-dtft1.json") +
            " --launch 2007-02-24T10:00Z --dt-s 5 --dz-m 100 --out " + out.string());
    EXPECT_EQ(r.code, 2) << r.output;
    r = run("predict --balloon " + sample("balloon-dtft1.json") +
            " --launch 2007-02-24T10:00Z --standard-atmosphere --profile x.csv --out " + out.string());
    EXPECT_EQ(r.code, 2) << r.output;
    const auto stall = temp("stall.csv");
    r = run("predict --balloon " + sample("balloon-dtft1.json") +
            " --launch 2007-02-24T10:00Z --thermal adiabatic --out " + stall.string());
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("did not reach float"), std::string::npos) << r.output;
    r = run("predict --balloon " + sample("balloon-dtft1.json") +
            " --launch 2007-02-24T10:00Z --to-altitude 2000 --out " + out.string());
    EXPECT_EQ(r.code, 0) << r.output;
    r = run("predict --balloon " + sample("balloon-dtft1.json") + " --launch 2007-02-24T10:00Z --out " + out.string());
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("--force"), std::string::npos) << r.output;
}

TEST(CliPredict, AProfileThatEndsTooLowWritesWhatExistsAndExitsOne) {
    const auto prof = temp("short-profile.csv");
    {
        std::ofstream p(prof);
        p << "altitude_m,pressure_pa,temperature_k,u_m_s,v_m_s\n";
        for (int z = 0; z <= 8000; z += 1000)
            p << z << "," << 101325.0 * std::exp(-z / 8000.0) << "," << 288.15 - 0.0065 * z << ",5,0\n";
    }
    const auto out = temp("short.csv");
    const Result r = run("predict --balloon " + sample("balloon-dtft1.json") +
                         " --launch 2007-02-24T10:00Z --profile " + prof.string() + " --out " + out.string());
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("outside the vertical profile"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("incomplete"), std::string::npos) << r.output;
    std::string header;
    EXPECT_GT(read_csv(out, header).size(), 50u);
}

// ---- Real forecasts (../shared/realdata; skipped when absent) ----

namespace {

std::filesystem::path realdata(const char* name) {
    const char* env = std::getenv("BDISP_REALDATA");
    return std::filesystem::path(env != nullptr ? env : BDISP_REALDATA_DIR) / name;
}

struct Track {
    std::vector<double> t, z, lat, lon, ve, vn;
};

Track read_track(const std::filesystem::path& p) {
    std::string header;
    Track k;
    for (const auto& r : read_csv(p, header)) {
        k.t.push_back(std::stod(r[0]));
        k.z.push_back(std::stod(r[1]));
        k.lat.push_back(std::stod(r[2]));
        k.lon.push_back(std::stod(r[3]));
        k.ve.push_back(std::stod(r[4]));
        k.vn.push_back(std::stod(r[5]));
    }
    return k;
}

// The east and north drift (m) of the track against the time integral of its winds.
void expect_drift_is_the_integral_of_the_winds(const Track& k) {
    double east = 0.0, north = 0.0;
    for (std::size_t i = 1; i < k.t.size(); ++i) {
        const double dt = k.t[i] - k.t[i - 1];
        east += 0.5 * dt * (k.ve[i] + k.ve[i - 1]);
        north += 0.5 * dt * (k.vn[i] + k.vn[i - 1]);
    }
    const double lat0 = k.lat.front() * bdisp::constants::deg_to_rad;
    const double r = bdisp::constants::wgs84_a_m;
    const double east_track = (k.lon.back() - k.lon.front()) * bdisp::constants::deg_to_rad * r * std::cos(lat0);
    const double north_track = (k.lat.back() - k.lat.front()) * bdisp::constants::deg_to_rad * r;
    // Flat-Earth with the equatorial radius: good to ~1% at 40N over tens of km.
    EXPECT_NEAR(east_track, east, 0.02 * std::hypot(east, north) + 50.0);
    EXPECT_NEAR(north_track, north, 0.02 * std::hypot(east, north) + 50.0);
}

}  // namespace

// The chain on a real model-level forecast: `bdisp profiles --format csv` names each row's model level as
// the file's messages do (ecCodes' grib_get is the truth), and `predict --profile` flies that CSV as
// `predict --forecast --profile-only` flies the file at the same site.
TEST(CliPredictRealData, ModelLevelProfilesCsvNamesTheGribLevelsAndPredictReadsIt) {
    const auto grib = realdata("ecmwf__metview-python__forecast_ml.grib");
    if (!std::filesystem::exists(grib)) GTEST_SKIP() << grib << " is absent (set BDISP_REALDATA)";
    const auto db = temp("ml.sqlite"), csv = temp("ml-profile.csv");
    Result r = run("ingest --db " + db.string() + " --site sardinia --lat-deg 39.93 --lon-deg 9.7 " + grib.string());
    ASSERT_EQ(r.code, 0) << r.output;
    r = run("profiles --db " + db.string() + " --site sardinia --format csv");
    ASSERT_EQ(r.code, 0) << r.output;
    std::ofstream(csv) << r.output;
    std::string header;
    const auto rows = read_csv(csv, header);
    const auto column = [&](const char* name) {
        std::stringstream ss(header);
        std::size_t i = 0;
        for (std::string c; std::getline(ss, c, ','); ++i)
            if (c == name) return i;
        ADD_FAILURE() << name << " not in " << header;
        return i;
    };
    const std::size_t level = column("level"), unit = column("level_unit");
    // The model levels of t in the file, from ecCodes' own tool, lowest (largest number) first.
    std::vector<long> levels;
    FILE* p = ::popen(("grib_get -w shortName=t -p level '" + grib.string() + "'").c_str(), "r");
    ASSERT_NE(p, nullptr);
    for (long l = 0; std::fscanf(p, "%ld", &l) == 1;) levels.push_back(l);
    ASSERT_EQ(::pclose(p), 0);
    std::sort(levels.rbegin(), levels.rend());
    ASSERT_EQ(rows.size(), levels.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
        EXPECT_EQ(rows[i][unit], "model_level");
        EXPECT_EQ(std::stol(rows[i][level]), levels[i]) << "row " << i;
    }
    const auto from_csv = temp("ml-from-csv.csv"), from_grib = temp("ml-from-grib.csv");
    r = run("predict --balloon " + sample("balloon-dtft1.json") + " --launch 2018-11-15T12:00Z --profile " +
            csv.string() + " --out " + from_csv.string());
    ASSERT_EQ(r.code, 0) << r.output;
    r = run("predict --balloon " + sample("balloon-dtft1.json") +
            " --launch 2018-11-15T12:00Z --profile-only --forecast " + grib.string() + " --out " + from_grib.string());
    ASSERT_EQ(r.code, 0) << r.output;
    const Track a = read_track(from_csv), b = read_track(from_grib);
    ASSERT_EQ(a.z.size(), b.z.size());
    // The CSV carries the profile to 16 significant digits: the same flight to well under a metre.
    for (std::size_t i = 0; i < a.z.size(); i += 25) {
        EXPECT_NEAR(a.z[i], b.z[i], 1e-3) << i;
        EXPECT_NEAR(a.lat[i], b.lat[i], 1e-8) << i;
        EXPECT_NEAR(a.lon[i], b.lon[i], 1e-8) << i;
    }
}

TEST(CliPredictRealData, IfsModelLevelForecastOverSardinia) {
    const auto grib = realdata("ecmwf__metview-python__forecast_ml.grib");
    if (!std::filesystem::exists(grib)) GTEST_SKIP() << grib << " is absent (set BDISP_REALDATA)";
    const auto out = temp("ifs.csv");
    // Run 2018-11-14 12Z, step +24 h: valid 2018-11-15 12Z, a daytime launch.
    const Result r =
        run("predict --balloon " + sample("balloon-dtft1.json") +
            " --launch 2018-11-15T12:00Z --profile-only --forecast " + grib.string() + " --out " + out.string());
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("forecast run 2018-11-14T12:00:00Z"), std::string::npos) << r.output;
    const Track k = read_track(out);
    const double rate = k.z.back() / k.t.back();
    EXPECT_GT(rate, 4.0);
    EXPECT_LT(rate, 6.0);
    EXPECT_GT(k.z.back(), 29500.0);
    EXPECT_LT(k.z.back(), 31500.0);
    expect_drift_is_the_integral_of_the_winds(k);
    // The winds along the track are the site profile decoded by the ingest stage, interpolated
    // linearly in altitude.
    const auto decoded = bdisp::ingest::decode_file(grib, 39.93, 9.70);
    const auto a = bdisp::ingest::assemble_profile(decoded.values.front().key, decoded.values);
    ASSERT_TRUE(a.complete()) << a.missing_text();
    const auto& lv = a.profile->levels;
    for (std::size_t i = 10; i < k.z.size(); i += 50) {
        const auto hi = std::upper_bound(lv.begin(), lv.end(), k.z[i],
                                         [](double z, const bdisp::ProfileLevel& l) { return z < l.altitude_m; });
        ASSERT_TRUE(hi != lv.begin() && hi != lv.end());
        const auto lo = hi - 1;
        const double w = (k.z[i] - lo->altitude_m) / (hi->altitude_m - lo->altitude_m);
        EXPECT_NEAR(k.ve[i], lo->u_m_s + w * (hi->u_m_s - lo->u_m_s), 1e-6) << k.z[i];
        EXPECT_NEAR(k.vn[i], lo->v_m_s + w * (hi->v_m_s - lo->v_m_s), 1e-6) << k.z[i];
    }
}

TEST(CliPredictRealData, GfsPressureLevelForecast) {
    const auto grib = realdata("jswhit__pygrib__gfs.grb");
    if (!std::filesystem::exists(grib)) GTEST_SKIP() << grib << " is absent (set BDISP_REALDATA)";
    const auto out = temp("gfs.csv");
    // Run 2011-10-08 00Z, step +72 h: valid 2011-10-11 00Z, a night launch (cold gas, slower).
    const Result r = run("predict --balloon " + sample("balloon-dtft1.json") +
                         " --launch 2011-10-11T00:00Z --forecast " + grib.string() + " --out " + out.string());
    ASSERT_EQ(r.code, 0) << r.output;
    const Track k = read_track(out);
    const double rate = k.z.back() / k.t.back();
    EXPECT_GT(rate, 2.5);
    EXPECT_LT(rate, 6.0);
    EXPECT_GT(k.z.back(), 29500.0);
    EXPECT_LT(k.z.back(), 31500.0);
    expect_drift_is_the_integral_of_the_winds(k);
}

TEST(CliPredictRealData, ALaunchTheForecastDoesNotCoverIsAClearError) {
    const auto grib = realdata("ecmwf__metview-python__forecast_ml.grib");
    if (!std::filesystem::exists(grib)) GTEST_SKIP() << grib << " is absent (set BDISP_REALDATA)";
    const auto out = temp("ifs-late.csv");
    Result r = run("predict --balloon " + sample("balloon-dtft1.json") + " --launch 2018-11-20T12:00Z --forecast " +
                   grib.string() + " --out " + out.string());
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("not covered"), std::string::npos) << r.output;
    r = run("predict --balloon " + sample("balloon-dtft1.json") + " --launch 2018-11-10T12:00Z --forecast " +
            grib.string() + " --out " + out.string());
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("issued after the launch"), std::string::npos) << r.output;
    r = run("predict --balloon " + sample("balloon-dtft1.json") +
            " --launch 2018-11-15T12:00Z --base 2018-11-13T00:00Z --forecast " + grib.string() + " --out " +
            out.string());
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("the forecast run 2018-11-13T00:00:00Z asked for is not in the files"), std::string::npos)
        << r.output;
}

TEST(CliPredictRealData, IfsFieldsInterpolatedHorizontallyStayCloseToTheSiteProfile) {
    const auto grib = realdata("ecmwf__metview-python__forecast_ml.grib");
    if (!std::filesystem::exists(grib)) GTEST_SKIP() << grib << " is absent (set BDISP_REALDATA)";
    const auto area = temp("ifs-area.csv"), site = temp("ifs-site.csv");
    const std::string common =
        "predict --balloon " + sample("balloon-dtft1.json") + " --launch 2018-11-15T12:00Z --forecast " + grib.string();
    Result r = run(common + " --out " + area.string());
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("13 x 13 points"), std::string::npos) << r.output;
    r = run(common + " --profile-only --out " + site.string());
    ASSERT_EQ(r.code, 0) << r.output;
    const Track a = read_track(area), s = read_track(site);
    expect_drift_is_the_integral_of_the_winds(a);
    // Over a ~25 km drift the 1.5-degree IFS field changes little: the two tracks end within 3 km.
    const double d_east = (a.lon.back() - s.lon.back()) * bdisp::constants::deg_to_rad * 6.37e6 *
                          std::cos(a.lat.back() * bdisp::constants::deg_to_rad);
    const double d_north = (a.lat.back() - s.lat.back()) * bdisp::constants::deg_to_rad * 6.37e6;
    EXPECT_LT(std::hypot(d_east, d_north), 3000.0);
    EXPECT_GT(std::hypot(d_east, d_north), 1.0);  // but they do differ: the field is really interpolated
    EXPECT_NEAR(a.z.back(), s.z.back(), 300.0);
}

TEST(CliPredictRealData, ATrajectoryLeavingTheForecastAreaStopsThereAndExitsOne) {
    const auto grib = realdata("ecmwf__metview-python__forecast_ml.grib");
    if (!std::filesystem::exists(grib)) GTEST_SKIP() << grib << " is absent (set BDISP_REALDATA)";
    const auto out = temp("ifs-small-area.csv");
    // +-0.1 deg of latitude (0.13 deg of longitude): the 0.27-degree eastward drift leaves it.
    const Result r =
        run("predict --balloon " + sample("balloon-dtft1.json") + " --launch 2018-11-15T12:00Z --forecast " +
            grib.string() + " --area-deg 0.1 --area-spacing-deg 0.05 --out " + out.string());
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("leaves the forecast area"), std::string::npos) << r.output;
    // ... and says how to widen it.
    EXPECT_NE(r.output.find("--area-deg 0.1 around the site): widen it, e.g. --area-deg 0.2"), std::string::npos)
        << r.output;
    const Track k = read_track(out);
    ASSERT_GT(k.t.size(), 10u);
    EXPECT_LT(k.z.back(), 29000.0);
    EXPECT_LT(k.lon.back(), 9.70 + 0.1 / std::cos(39.93 * bdisp::constants::deg_to_rad) + 1e-9);
    // disperse's LinCov flies the same nominal ascent and says the same.
    const auto models = temp("wind-models.json");
    std::ofstream(models) << R"({"models": [{"lead_h": 18, "variable": "u", "r0": 4.0, "z_m": 1700},
        {"lead_h": 18, "variable": "v", "r0": 4.0, "z_m": 1700}, {"lead_h": 18, "variable": "t", "r0": 0.5, "z_m": 1300},
        {"lead_h": 18, "variable": "p", "r0": 150, "z_m": 3400}]})";
    const auto disp = bdisp::test::temp_dir("predict-small-area-disperse");
    const Result d = run("disperse --models " + models.string() + " --lead-h 18 --balloon " +
                         sample("balloon-dtft1.json") + " --launch 2018-11-15T12:00Z --forecast " + grib.string() +
                         " --area-deg 0.1 --area-spacing-deg 0.05 --altitudes-m 5000 --no-plots --gas-mass-nodes 0 "
                         "--out " +
                         (disp / "d").string());
    EXPECT_NE(d.output.find("bdisp disperse: the flight reached the edge of the decoded area"), std::string::npos)
        << d.output;
}

TEST(CliPredict, NumericSensitivitiesOnAnAltitudeGrid) {
    const auto out = temp("dz-numeric.csv");
    const Result r = run("predict --balloon " + sample("balloon-dtft1.json") +
                         " --launch 2007-02-24T10:00Z --dz-m 1000 --sensitivity numeric --out " + out.string());
    ASSERT_EQ(r.code, 0) << r.output;
    std::string header;
    const auto rows = read_csv(out, header);
    ASSERT_EQ(rows.size(), 32u);  // 0, 1000, ..., 30000 m and the float point
    for (std::size_t i = 1; i + 1 < rows.size(); ++i) {
        EXPECT_DOUBLE_EQ(std::stod(rows[i][1]), 1000.0 * static_cast<double>(i));
        ASSERT_EQ(rows[i].size(), 17u);
        EXPECT_LT(std::stod(rows[i][13]), 0.0) << i;  // dvz_dp
        EXPECT_LT(std::stod(rows[i][14]), 0.0) << i;  // dvz_dt
        EXPECT_GT(std::stod(rows[i][15]), 0.0) << i;  // dvz_dm
    }
    EXPECT_GT(std::stod(rows.back()[1]), 30000.0);  // float
}

TEST(CliPredictRealData, ALaunchSiteOutsideTheForecastGridIsAClearError) {
    const auto grib = realdata("ecmwf__metview-python__forecast_ml.grib");
    if (!std::filesystem::exists(grib)) GTEST_SKIP() << grib << " is absent (set BDISP_REALDATA)";
    // The same balloon launched from 10N: the IFS file covers 31.5..81N only.
    const auto balloon = temp("balloon-10n.json");
    {
        std::ifstream in(sample("balloon-dtft1.json"));
        std::stringstream ss;
        ss << in.rdbuf();
        std::string text = ss.str();
        const auto at = text.find("39.93");
        ASSERT_NE(at, std::string::npos);
        text.replace(at, 5, "10.0");
        std::ofstream(balloon) << text;
    }
    const auto out = temp("ifs-10n.csv");
    const Result r = run("predict --balloon " + balloon.string() + " --launch 2018-11-15T12:00Z --forecast " +
                         grib.string() + " --out " + out.string());
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("do not cover the launch site 10.0000N"), std::string::npos) << r.output;
}

// A forecast folder as users keep it, with a README and bdisp synth's truth.json beside the GRIB
// files (hostile GRIB, docs/robustness.md): the other files are named on stderr and left out; a folder without any GRIB
// file is one sentence naming it.
TEST(CliPredictRealData, AForecastFolderWithOtherFilesNamesThemAndFliesOnItsGribFiles) {
    const auto grib = realdata("ecmwf__metview-python__forecast_ml.grib");
    if (!std::filesystem::exists(grib)) GTEST_SKIP() << grib << " is absent (set BDISP_REALDATA)";
    const auto dir =
        std::filesystem::temp_directory_path() / ("bdisp-test-predict-folder-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir / "fc");
    std::filesystem::create_directories(dir / "docs");
    std::filesystem::create_symlink(std::filesystem::absolute(grib), dir / "fc" / "forecast_ml.grib");
    std::ofstream(dir / "fc" / "README.txt") << "IFS forecasts for the campaign\n";
    std::ofstream(dir / "fc" / "truth.json") << "{}\n";
    std::ofstream(dir / "docs" / "README.txt") << "no forecasts here\n";
    const std::string common = "predict --balloon " + sample("balloon-dtft1.json") +
                               " --launch 2018-11-15T12:00Z --profile-only --to-altitude 5000 --overwrite --out " +
                               (dir / "track.csv").string() + " --forecast ";
    Result r = run(common + (dir / "fc").string());
    EXPECT_EQ(r.code, 0) << r.output;
    EXPECT_NE(
        r.output.find("bdisp predict: skipped 2 files of the folder " + (dir / "fc").string() + " that are not GRIB"),
        std::string::npos)
        << r.output;
    EXPECT_NE(r.output.find(": README.txt, truth.json"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("forecast run 2018-11-14T12:00:00Z"), std::string::npos) << r.output;
    r = run(common + (dir / "docs").string());
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("the forecast folder '" + (dir / "docs").string() + "' holds no GRIB file (1 other file"),
              std::string::npos)
        << r.output;
    std::filesystem::remove_all(dir);
}

// predict decodes each forecast file in a supervised worker process, as ingest does.
// The track is the same bit for bit as decoding in the process (--no-isolation), on the lattice
// (the default) and at the site; a file whose decoding hangs (a named pipe nobody writes to: the
// worker's open blocks) stops after --decode-timeout with one sentence, and a worker killed by
// SIGSEGV (as a crash inside ecCodes would) is named with its signal; predict exits 1, not by a
// signal of its own.
TEST(CliPredictRealData, ForecastDecodingInAWorkerIsTheSameAndACrashOrHangIsOneSentence) {
    const auto grib = realdata("ecmwf__metview-python__forecast_ml.grib");
    if (!std::filesystem::exists(grib)) GTEST_SKIP() << grib << " is absent (set BDISP_REALDATA)";
    const auto dir =
        std::filesystem::temp_directory_path() / ("bdisp-test-predict-isolation-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    auto slurp = [](const std::filesystem::path& p) {
        std::ifstream in(p);
        std::stringstream ss;
        ss << in.rdbuf();
        return ss.str();
    };
    const std::string common = "predict --balloon " + sample("balloon-dtft1.json") +
                               " --launch 2018-11-15T12:00Z --to-altitude 12000 --overwrite --forecast ";
    for (const char* mode : {"", " --profile-only"}) {
        const Result iso = run(common + grib.string() + mode + " --out " + (dir / "iso.csv").string());
        ASSERT_EQ(iso.code, 0) << iso.output;
        const Result in = run(common + grib.string() + mode + " --no-isolation --out " + (dir / "in.csv").string());
        ASSERT_EQ(in.code, 0) << in.output;
        EXPECT_EQ(slurp(dir / "iso.csv"), slurp(dir / "in.csv")) << mode;
    }
    const auto fifo = dir / "hang.grib";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const Result hang =
        run(common + grib.string() + " " + fifo.string() + " --decode-timeout 3 --out " + (dir / "hang.csv").string());
    EXPECT_EQ(hang.code, 1) << hang.output;
    EXPECT_NE(hang.output.find("decoding " + fifo.string() + " stopped after 3 s (at message 1)"), std::string::npos)
        << hang.output;
    // The worker blocked on the pipe gets SIGSEGV from outside. Under AddressSanitizer (./run
    // sanitize) ASan's own SEGV handler would catch it and exit 1; handle_segv=0 lets the signal
    // kill the worker as it does in the normal build (other builds ignore ASAN_OPTIONS).
    {
        std::ofstream sh(dir / "kill.sh");
        sh << "ASAN_OPTIONS=\"${ASAN_OPTIONS:+$ASAN_OPTIONS:}handle_segv=0\" " << BDISP_BINARY << " " << common
           << fifo.string() << " --out " << (dir / "crash.csv").string()
           << " & pid=$!\n"
              "for i in $(seq 1200); do\n"
              "  w=$(pgrep -P $pid -f decode-worker)\n"
              "  [ -n \"$w\" ] && grep -q wait_for_partner /proc/$w/wchan && break\n"
              "  sleep 0.05\n"
              "done\n"
              "kill -SEGV $w\nwait $pid\n";
    }
    const std::string cmd = "bash " + (dir / "kill.sh").string() + " 2>&1";
    std::string out;
    FILE* p = popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::array<char, 4096> buf{};
    while (fgets(buf.data(), buf.size(), p) != nullptr) out += buf.data();
    const int status = pclose(p);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << out;
    EXPECT_NE(out.find("ecCodes crashed on message 1 of " + fifo.string() + " (signal 11, SIGSEGV)"), std::string::npos)
        << out;
    std::filesystem::remove_all(dir);
}

// A track that drifts west across the antimeridian (a launch at 34S 179.98W in a 20 m/s easterly):
// its GeoJSON is a MultiLineString cut at 180 (RFC 7946 section 3.1.9) and its KML a MultiGeometry,
// every longitude in [-180, 180]; the CSV keeps the simulator's continuous longitude.
TEST(CliPredict, ATrackAcrossTheAntimeridianIsCutInItsGeoJsonAndKml) {
    const auto wind = temp("easterly.csv");
    std::ofstream(wind) << "altitude_m,u_m_s,v_m_s\n0,-20,0\n40000,-20,0\n";
    const std::string common = "predict --balloon " + sample("balloon-dtft1.json") +
                               " --launch 2007-02-24T10:00Z --launch-lat -34 --launch-lon -179.98 --to-altitude 5000 "
                               "--standard-atmosphere --wind-profile " +
                               wind.string();
    const auto gj = temp("pacific.geojson");
    Result r = run(common + " --format geojson --out " + gj.string());
    ASSERT_EQ(r.code, 0) << r.output;
    std::ifstream in(gj);
    const auto g = nlohmann::json::parse(in);
    const auto& line = g["features"][0]["geometry"];
    ASSERT_EQ(line["type"], "MultiLineString") << line.dump().substr(0, 300);
    ASSERT_EQ(line["coordinates"].size(), 2u);
    EXPECT_DOUBLE_EQ(line["coordinates"][0].back()[0].get<double>(), -180.0);
    EXPECT_DOUBLE_EQ(line["coordinates"][1].front()[0].get<double>(), 180.0);
    EXPECT_DOUBLE_EQ(line["coordinates"][0].back()[1].get<double>(), line["coordinates"][1].front()[1].get<double>());
    for (const auto& part : line["coordinates"])
        for (const auto& p : part) {
            EXPECT_GE(p[0].get<double>(), -180.0);
            EXPECT_LE(p[0].get<double>(), 180.0);
        }
    const double last = g["features"][1]["geometry"]["coordinates"][0].get<double>();
    EXPECT_GT(last, 179.0) << "the last point wrapped";
    EXPECT_LT(last, 180.0);
    const auto kml = temp("pacific.kml");
    r = run(common + " --format kml --out " + kml.string());
    ASSERT_EQ(r.code, 0) << r.output;
    std::ifstream in2(kml);
    std::stringstream ss2;
    ss2 << in2.rdbuf();
    EXPECT_NE(ss2.str().find("<MultiGeometry>"), std::string::npos);
    // The cut's two ends, each a coordinate tuple of its own (after ">" or a space in KML).
    const auto has_tuple = [&](const std::string& lon) {
        return ss2.str().find(">" + lon + ",") != std::string::npos ||
               ss2.str().find(" " + lon + ",") != std::string::npos;
    };
    EXPECT_TRUE(has_tuple("-180.0000000")) << ss2.str().substr(0, 2000);
    EXPECT_TRUE(has_tuple("180.0000000")) << ss2.str().substr(0, 2000);
    const auto csv = temp("pacific.csv");
    r = run(common + " --out " + csv.string());
    ASSERT_EQ(r.code, 0) << r.output;
    std::string header;
    const auto rows = read_csv(csv, header);
    ASSERT_GT(rows.size(), 10u);
    EXPECT_LT(std::stod(rows.back()[3]), -180.0) << "continuous longitude in the CSV";
}

namespace {

// An RFC 3339 UTC instant ("YYYY-MM-DDTHH:MM:SS[.fff]Z") as seconds since 1970, read with the C
// library (timegm), not with bdisp's own datetime code. NaN when it is not one.
double utc_seconds(const std::string& text) {
    std::tm tm{};
    double seconds = 0.0;
    char zone = 0;
    int n = 0;
    if (std::sscanf(text.c_str(), "%4d-%2d-%2dT%2d:%2d:%lf%c%n", &tm.tm_year, &tm.tm_mon, &tm.tm_mday, &tm.tm_hour,
                    &tm.tm_min, &seconds, &zone, &n) != 7 ||
        zone != 'Z' || static_cast<std::size_t>(n) != text.size())
        return NAN;
    tm.tm_year -= 1900;
    tm.tm_mon -= 1;
    return static_cast<double>(timegm(&tm)) + seconds;
}

// 2007-02-24T10:00:00Z, the launch of the tests below (timegm of the civil date, not bdisp's).
double launch_2007() {
    std::tm tm{};
    tm.tm_year = 107;
    tm.tm_mon = 1;
    tm.tm_mday = 24;
    tm.tm_hour = 10;
    return static_cast<double>(timegm(&tm));
}

struct XmlDocFree {
    void operator()(xmlDoc* d) const noexcept { xmlFreeDoc(d); }
};

// The text of every element `local_name` in namespace `ns` under `node`, in document order.
void collect(xmlNode* node, const char* ns, const char* local_name, std::vector<std::string>& out) {
    for (xmlNode* n = node; n != nullptr; n = n->next) {
        if (n->type == XML_ELEMENT_NODE && n->ns != nullptr &&
            std::string(reinterpret_cast<const char*>(n->ns->href)) == ns &&
            std::string(reinterpret_cast<const char*>(n->name)) == local_name) {
            xmlChar* text = xmlNodeGetContent(n);
            out.emplace_back(text != nullptr ? reinterpret_cast<const char*>(text) : "");
            xmlFree(text);
        }
        collect(n->children, ns, local_name, out);
    }
}

constexpr const char* kml_ns = "http://www.opengis.net/kml/2.2";
constexpr const char* gx_ns = "http://www.google.com/kml/ext/2.2";

std::vector<std::string> kml_elements(const std::filesystem::path& p, const char* ns, const char* name) {
    const std::unique_ptr<xmlDoc, XmlDocFree> doc(xmlReadFile(p.c_str(), nullptr, XML_PARSE_NONET));
    std::vector<std::string> out;
    if (doc) collect(xmlDocGetRootElement(doc.get()), ns, name, out);
    return out;
}

nlohmann::json read_json(const std::filesystem::path& p) {
    std::ifstream in(p);
    return nlohmann::json::parse(in);
}

}  // namespace

// One simulation, four files, the format of each from its extension; every file carries the UTC
// instant of every point, launch + time_s, read back with an XML parser, a JSON parser and timegm.
TEST(CliPredict, SeveralOutputsFromOneRunEachInTheFormatOfItsExtensionWithTheTimeOfEveryPoint) {
    const auto dir = bdisp::test::temp_dir("predict-outputs-dir");
    const Result r = run("predict --balloon " + sample("balloon-dtft1.json") +
                         " --launch 2007-02-24T10:00Z --to-altitude-m 5000 --out " + (dir / "t.csv").string() +
                         " --out " + (dir / "t.KML").string() + " --out " + (dir / "t.geojson").string() + " --out " +
                         (dir / "t.json").string());
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), std::filesystem::directory_iterator{}), 4)
        << "no temporary file is left";

    // CSV: time_utc, the last column, is launch + time_s.
    std::string header;
    const auto rows = read_csv(dir / "t.csv", header);
    EXPECT_EQ(header, bdisp::report::trajectory_csv_header);
    ASSERT_EQ(header.substr(header.rfind(',') + 1), "time_utc");
    ASSERT_GT(rows.size(), 20u);
    std::vector<double> time_s;
    for (const auto& row : rows) {
        ASSERT_EQ(row.size(), 17u);
        time_s.push_back(std::stod(row[0]));
        EXPECT_NEAR(utc_seconds(row[16]), launch_2007() + time_s.back(), 5e-4) << row[16];
    }
    EXPECT_EQ(rows.front()[16], "2007-02-24T10:00:00Z");

    // KML: a gx:Track with one <when> per <gx:coord>, strictly increasing, the CSV's instants and positions.
    const auto when = kml_elements(dir / "t.KML", kml_ns, "when");
    const auto coord = kml_elements(dir / "t.KML", gx_ns, "coord");
    ASSERT_EQ(kml_elements(dir / "t.KML", gx_ns, "Track").size(), 1u);
    ASSERT_EQ(when.size(), rows.size());
    ASSERT_EQ(coord.size(), rows.size());
    for (std::size_t i = 0; i < when.size(); ++i) {
        const double t = utc_seconds(when[i]);
        EXPECT_NEAR(t, launch_2007() + time_s[i], 5e-4) << when[i];
        if (i > 0) {
            EXPECT_GT(t, utc_seconds(when[i - 1])) << i;
        }
        double lon = NAN, lat = NAN, alt = NAN;
        ASSERT_EQ(std::sscanf(coord[i].c_str(), "%lf %lf %lf", &lon, &lat, &alt), 3) << coord[i];
        EXPECT_NEAR(lon, std::stod(rows[i][3]), 1e-7);
        EXPECT_NEAR(lat, std::stod(rows[i][2]), 1e-7);
        EXPECT_NEAR(alt, std::stod(rows[i][1]), 0.05);
    }
    // The plain LineString stays, for viewers without the gx extension.
    EXPECT_EQ(kml_elements(dir / "t.KML", kml_ns, "LineString").size(), 1u);

    // GeoJSON: "times" on the LineString, one per position.
    const auto g = read_json(dir / "t.geojson");
    const auto& track = g["features"][0];
    ASSERT_EQ(track["geometry"]["type"], "LineString");
    ASSERT_EQ(track["properties"]["times"].size(), track["geometry"]["coordinates"].size());
    ASSERT_EQ(track["properties"]["times"].size(), rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i)
        EXPECT_NEAR(utc_seconds(track["properties"]["times"][i].get<std::string>()), launch_2007() + time_s[i], 5e-4);
    EXPECT_NEAR(utc_seconds(g["features"][1]["properties"]["time_utc"].get<std::string>()),
                launch_2007() + time_s.back(), 5e-4);

    // Tawhiri: one ascent stage (no float: the run stops at 5000 m), the same points.
    const auto t = read_json(dir / "t.json");
    ASSERT_EQ(t["prediction"].size(), 1u);
    EXPECT_EQ(t["prediction"][0]["stage"], "ascent");
    const auto& trajectory = t["prediction"][0]["trajectory"];
    ASSERT_EQ(trajectory.size(), rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
        EXPECT_NEAR(utc_seconds(trajectory[i]["datetime"].get<std::string>()), launch_2007() + time_s[i], 5e-4);
        EXPECT_NEAR(trajectory[i]["latitude"].get<double>(), std::stod(rows[i][2]), 1e-9);
        EXPECT_NEAR(trajectory[i]["longitude"].get<double>(), std::stod(rows[i][3]), 1e-9);  // 9.7E: the same in 0..360
        EXPECT_NEAR(trajectory[i]["altitude"].get<double>(), std::stod(rows[i][1]), 1e-6);
    }
    EXPECT_EQ(t["request"]["launch_datetime"], "2007-02-24T10:00:00Z");
    EXPECT_EQ(t["request"]["version"], 1);
    EXPECT_EQ(t["request"]["profile"], "bdisp_ascent");
}

TEST(CliPredict, AnUnknownExtensionOrFormatWithSeveralOutputsIsAUsageErrorAndWritesNothing) {
    const auto dir = bdisp::test::temp_dir("predict-outputs-bad");
    const std::string common =
        "predict --balloon " + sample("balloon-dtft1.json") + " --launch 2007-02-24T10:00Z --to-altitude-m 2000";
    Result r = run(common + " --out " + (dir / "track.png").string());
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("--out"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("'.png'"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(".csv, .geojson, .kml or .json"), std::string::npos) << r.output;
    r = run(common + " --out " + (dir / "track").string());
    EXPECT_EQ(r.code, 2) << r.output;
    r = run(common + " --format kml --out " + (dir / "a.kml").string() + " --out " + (dir / "b.kml").string());
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("--format"), std::string::npos) << r.output;
    r = run(common + " --out " + (dir / "a.kml").string() + " --out " + (dir / "." / "a.kml").string());
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("given twice"), std::string::npos) << r.output;
    EXPECT_TRUE(std::filesystem::is_empty(dir));
    // --format wins over the extension, and says so.
    r = run(common + " --format kml --out " + (dir / "k.csv").string());
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("is written as kml, as --format asks"), std::string::npos) << r.output;
    EXPECT_EQ(kml_elements(dir / "k.csv", gx_ns, "Track").size(), 1u);
}

TEST(CliPredict, OneOutputThatExistsRefusesTheRunAndNoOtherFileIsWritten) {
    const auto dir = bdisp::test::temp_dir("predict-outputs-exists");
    std::ofstream(dir / "b.kml") << "keep me";
    const std::string common = "predict --balloon " + sample("balloon-dtft1.json") +
                               " --launch 2007-02-24T10:00Z --to-altitude-m 2000 --out " + (dir / "a.csv").string() +
                               " --out " + (dir / "b.kml").string();
    Result r = run(common);
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find((dir / "b.kml").string() + " exists; use --force"), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir / "a.csv"));
    std::ifstream in(dir / "b.kml");
    std::string kept;
    std::getline(in, kept);
    EXPECT_EQ(kept, "keep me");
    r = run(common + " --force --out " + (dir / "missing" / "c.geojson").string());
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("does not exist"), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir / "a.csv"));
    r = run(common + " --force");
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_EQ(kml_elements(dir / "b.kml", gx_ns, "Track").size(), 1u);
    EXPECT_TRUE(std::filesystem::exists(dir / "a.csv"));
}

// The float point is Tawhiri's float stage: the ascent's last point, its boundary shared as
// Tawhiri's stages share theirs.
TEST(CliPredict, TawhiriJsonOfAFloatingRunHasAnAscentAndAFloatStage) {
    const auto out = temp("float-tawhiri.json");
    const Result r =
        run("predict --balloon " + sample("balloon-dtft1.json") +
            " --launch 2007-02-24T10:00Z --standard-atmosphere --format tawhiri --dt-s 60 --out " + out.string());
    ASSERT_EQ(r.code, 0) << r.output;
    const auto t = read_json(out);
    ASSERT_EQ(t["prediction"].size(), 2u);
    EXPECT_EQ(t["prediction"][0]["stage"], "ascent");
    EXPECT_EQ(t["prediction"][1]["stage"], "float");
    const auto& ascent = t["prediction"][0]["trajectory"];
    const auto& flt = t["prediction"][1]["trajectory"];
    ASSERT_EQ(flt.size(), 1u);
    EXPECT_EQ(flt[0], ascent.back());
    EXPECT_GT(flt[0]["altitude"].get<double>(), 30000.0);
    EXPECT_EQ(t["request"]["profile"], "float_profile");
    EXPECT_DOUBLE_EQ(t["request"]["float_altitude"].get<double>(), flt[0]["altitude"].get<double>());
    EXPECT_TRUE(t["metadata"]["complete"].get<bool>());
    for (std::size_t i = 1; i < ascent.size(); ++i)
        EXPECT_GT(utc_seconds(ascent[i]["datetime"].get<std::string>()),
                  utc_seconds(ascent[i - 1]["datetime"].get<std::string>()));
}

// A device is written in place (never renamed over) and needs no extension: CSV to /dev/stdout.
TEST(CliPredict, ADeviceOutputIsWrittenInPlaceAsCsv) {
    const Result r = run("predict --balloon " + sample("balloon-dtft1.json") +
                         " --launch 2007-02-24T10:00Z --to-altitude-m 1000 --out /dev/stdout --out /dev/null");
    ASSERT_EQ(r.code, 0) << r.output;
    // stdout and stderr together: the header on a line of its own.
    EXPECT_NE(r.output.find(std::string("\n") + bdisp::report::trajectory_csv_header + "\n"), std::string::npos)
        << r.output.substr(0, 300);
    EXPECT_FALSE(std::filesystem::exists("/dev/null.part"));
    EXPECT_FALSE(std::filesystem::is_regular_file("/dev/null"));
}

// An ensemble: the control forecast (type fc, number 0) and member 3 (type pf, stream enfo), made
// from it with ecCodes' grib_set, its u raised by exactly 5 m/s at every point (offsetValuesBy).
// `--member 3` flies member 3: T and p are the control's, so the altitude at every time is nearly
// the same, and the track is 5 m/s x time further east; without --member the control is flown. A
// member the files do not hold is one sentence naming it (exit 1); --member without --forecast
// is a usage error (exit 2). On the lattice (the default, decoded in worker processes) and at the site.
TEST(CliPredict, MemberPicksOneEnsembleMemberOfTheForecastFiles) {
    const auto dir =
        std::filesystem::temp_directory_path() / ("bdisp-test-predict-member-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    Result r = run("synth --out " + (dir / "a").string() +
                   " --days 1 --run-hours 0 --steps-h 6,12 --bbox-deg 42/7/38/13 --grid-step-deg 0.5");
    ASSERT_EQ(r.code, 0) << r.output;
    std::filesystem::create_directories(dir / "ens");
    const auto control = dir / "a" / "fc" / "fc_20070101_00.grib";
    ASSERT_TRUE(std::filesystem::exists(control));
    std::filesystem::copy_file(control, dir / "ens" / "control.grib");
    const std::string set = "grib_set -s type=pf,stream=enfo,number=3 " + control.string() + " " +
                            (dir / "m3.grib").string() + " && grib_set -w shortName=u -s offsetValuesBy=5 " +
                            (dir / "m3.grib").string() + " " + (dir / "ens" / "member3.grib").string();
    ASSERT_EQ(std::system(set.c_str()), 0) << set;
    for (const std::string mode : {"", " --profile-only"}) {
        auto fly = [&](const std::string& member, const std::string& name) {
            const auto out = dir / name;
            const Result f = run("predict --balloon " + sample("balloon-dtft1.json") +
                                 " --launch 2007-01-01T07:00Z --to-altitude-m 20000 --force --out " + out.string() +
                                 " --forecast " + (dir / "ens").string() + mode + member);
            EXPECT_EQ(f.code, 0) << f.output;
            std::string header;
            auto rows = read_csv(out, header);
            return std::make_pair(header, rows);
        };
        const auto [h0, c0] = fly("", "control.csv");
        const auto [h3, c3] = fly(" --member 3", "member3.csv");
        ASSERT_EQ(h0, h3);
        ASSERT_EQ(c0.size(), c3.size());
        ASSERT_GT(c0.size(), 10u);
        std::vector<std::string> cols;
        {
            std::stringstream ss(h0);
            std::string c;
            while (std::getline(ss, c, ',')) cols.push_back(c);
        }
        const auto col = [&](const char* name) {
            return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), name) - cols.begin());
        };
        const std::size_t t = col("time_s"), z = col("altitude_m"), lat = col("lat_deg"), lon = col("lon_deg");
        ASSERT_LT(std::max({t, z, lat, lon}), cols.size()) << h0;
        for (std::size_t i = 0; i < c0.size(); i += 10) {
            const double time_s = std::stod(c0[i][t]);
            // u moves the balloon only: the altitude changes only through what the position changes (the sun
            // it sees, by day; on the lattice also synth's temperature at other points).
            EXPECT_NEAR(std::stod(c3[i][z]), std::stod(c0[i][z]), 0.005 * std::stod(c0[i][z]) + 5.0) << mode;
            // East displacement of member 3 against the control: 5 m/s x time, on the sphere at this latitude.
            const double lat_rad = std::stod(c0[i][lat]) * bdisp::constants::deg_to_rad;
            const double dlon = std::stod(c3[i][lon]) - std::stod(c0[i][lon]);
            const double east_m = dlon * bdisp::constants::deg_to_rad * 6371000.0 * std::cos(lat_rad);
            EXPECT_NEAR(east_m, 5.0 * time_s, 0.01 * 5.0 * time_s + 1.0) << "t = " << time_s << mode;
            EXPECT_NEAR(std::stod(c3[i][lat]), std::stod(c0[i][lat]), 1e-3) << mode;
        }
    }
    r = run("predict --balloon " + sample("balloon-dtft1.json") + " --launch 2007-01-01T07:00Z --force --out " +
            (dir / "x.csv").string() + " --forecast " + (dir / "ens").string() + " --member 7");
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("no forecast of ensemble member 7"), std::string::npos) << r.output;
    r = run("predict --balloon " + sample("balloon-dtft1.json") + " --launch 2007-01-01T07:00Z --out " +
            (dir / "y.csv").string() + " --member 3");
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("--member"), std::string::npos) << r.output;
    std::filesystem::remove_all(dir);
}
