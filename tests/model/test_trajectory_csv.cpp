#include "core/error.hpp"
#include "model/trajectory_csv.hpp"
#include "tests/support/cli.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

using namespace bdisp;
using namespace bdisp::model;

namespace {
std::filesystem::path write(const std::string& name, const std::string& text) {
    const auto p = bdisp::test::temp_dir("traj") / name;
    std::ofstream(p) << text;
    return p;
}
const std::string header = "time_s,altitude_m,lat_deg,lon_deg,v_east_m_s,v_north_m_s,v_up_m_s,t_air_k,p_air_pa";
}  // namespace

TEST(TrajectoryCsv, ReadsColumnsInAnyOrderWithExtraColumns) {
    const auto p = write("a.csv",
                         "note,altitude_m,time_s,lat_deg,lon_deg,v_east_m_s,v_north_m_s,v_up_m_s,t_air_k,p_air_pa\n"
                         "x,0,0,39.93,9.7,1,2,5,288,101325\nx,500,100,39.94,9.71,1.5,2.5,5.2,285,95000\n");
    const auto t = read_trajectory_csv(p);
    ASSERT_EQ(t.size(), 2u);
    EXPECT_EQ(t.altitude_m[1], 500.0);
    EXPECT_EQ(t.time_s[1], 100.0);
    EXPECT_FALSE(t.has_sensitivities());
}

TEST(TrajectoryCsv, ReadsEmptySensitivityCellsAsNotANumber) {
    const auto full = write("b.csv", header +
                                         ",dvz_dp,dvz_dt,dvz_dm\n0,0,39.9,9.7,1,2,5,288,101325,-1e-5,0.01,0.003\n"
                                         "100,500,39.9,9.7,1,2,5,285,95000,-1e-5,0.01,0.003\n");
    EXPECT_TRUE(read_trajectory_csv(full).has_sensitivities());
    const auto gap = write("c.csv", header +
                                        ",dvz_dp,dvz_dt,dvz_dm\n0,0,39.9,9.7,1,2,5,288,101325,,,\n"
                                        "100,500,39.9,9.7,1,2,5,285,95000,-1e-5,0.01,0.003\n");
    const auto t = read_trajectory_csv(gap);
    ASSERT_TRUE(t.has_sensitivities());
    EXPECT_TRUE(std::isnan(t.dvz_dp[0]));
    EXPECT_EQ(t.dvz_dm[1], 0.003);
}

TEST(TrajectoryCsv, NamesTheMissingColumnAndTheBadCell) {
    const auto p = write("d.csv", "time_s,altitude_m,lat_deg,lon_deg\n0,0,1,2\n");
    try {
        read_trajectory_csv(p);
        FAIL();
    } catch (const DataError& e) {
        EXPECT_NE(std::string(e.what()).find("v_east_m_s"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("d.csv"), std::string::npos) << e.what();
    }
    const auto bad = write("e.csv", header + "\n0,0,39.9,9.7,1,2,5,288,101325\n100,abc,39.9,9.7,1,2,5,285,95000\n");
    try {
        read_trajectory_csv(bad);
        FAIL();
    } catch (const DataError& e) {
        EXPECT_NE(std::string(e.what()).find("row 3, column altitude_m"), std::string::npos) << e.what();
    }
}

TEST(TrajectoryCsv, AscendingPartSkipsTheLaunchFromRestAndStopsAtFloat) {
    const auto p =
        write("f.csv", header +
                           "\n0,0,39.9,9.7,1,2,0,288,1e5\n1,1,39.9,9.7,1,2,5,288,1e5\n"
                           "2,6,39.9,9.7,1,2,5,288,1e5\n3,10,39.9,9.7,1,2,0,288,1e5\n4,10,39.9,9.7,1,2,0,288,1e5\n");
    const auto r = ascending_rows(read_trajectory_csv(p));
    EXPECT_EQ(r.first, 1u);
    EXPECT_EQ(r.last, 3u);
}

TEST(TrajectoryCsv, AFileWithTheOldMpsColumnNamesReadsTheSame) {
    // Trajectories written before the columns took the unit suffix of the rest (v_east_mps).
    const std::string rows = "0,0,39.93,9.7,1,2,5,288,101325\n100,500,39.94,9.71,1.5,2.5,5.2,285,95000\n";
    const auto now = read_trajectory_csv(write("now.csv", header + "\n" + rows));
    const auto old = read_trajectory_csv(write(
        "old.csv", "time_s,altitude_m,lat_deg,lon_deg,v_east_mps,v_north_mps,v_up_mps,t_air_k,p_air_pa\n" + rows));
    ASSERT_EQ(old.size(), 2u);
    EXPECT_EQ(old.v_east_m_s, now.v_east_m_s);
    EXPECT_EQ(old.v_north_m_s, now.v_north_m_s);
    EXPECT_EQ(old.v_up_m_s, now.v_up_m_s);
    EXPECT_EQ(old.v_up_m_s[1], 5.2);
}

TEST(TrajectoryCsv, TimeUtcGivesTheLaunchAndAFileWithoutItReadsAsBefore) {
    const std::string rows = "0,0,39.93,9.7,1,2,5,288,101325\n100.25,500,39.94,9.71,1.5,2.5,5.2,285,95000\n";
    const auto without = read_trajectory_csv(write("no-utc.csv", header + "\n" + rows));
    EXPECT_FALSE(without.launch_utc_s.has_value());
    ASSERT_EQ(without.size(), 2u);
    // 2007-02-24T10:00:00Z = 1172311200 s.
    const auto with = read_trajectory_csv(
        write("utc.csv", header + ",time_utc\n0,0,39.93,9.7,1,2,5,288,101325,2007-02-24T10:00:00Z\n"
                                  "100.25,500,39.94,9.71,1.5,2.5,5.2,285,95000,2007-02-24T10:01:40.250Z\n"));
    ASSERT_TRUE(with.launch_utc_s.has_value());
    EXPECT_NEAR(*with.launch_utc_s, 1172311200.0, 1e-6);
    EXPECT_EQ(with.altitude_m, without.altitude_m);
    try {
        read_trajectory_csv(
            write("utc-bad.csv", header + ",time_utc\n0,0,39.93,9.7,1,2,5,288,101325,2007-02-24T10:00:00Z\n"
                                          "100,500,39.94,9.71,1.5,2.5,5.2,285,95000,2007-02-24T11:00:00Z\n"));
        ADD_FAILURE() << "a time_utc that is not launch + time_s is refused";
    } catch (const bdisp::DataError& e) {
        EXPECT_NE(std::string(e.what()).find("row 3: time_utc 2007-02-24T11:00:00Z"), std::string::npos) << e.what();
    }
}
