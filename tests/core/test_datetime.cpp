#include "core/datetime.hpp"
#include "core/error.hpp"

#include <gtest/gtest.h>

using namespace bdisp;

TEST(Datetime, DaysFromCivilMatchesKnownDates) {
    EXPECT_EQ(days_from_civil(1970, 1, 1), 0);
    EXPECT_EQ(days_from_civil(2000, 3, 1), 11017);   // date -d 2000-03-01 +%s / 86400
    EXPECT_EQ(days_from_civil(2007, 2, 24), 13568);  // DTFT1 launch day
    const CivilDate c = civil_from_days(13568);
    EXPECT_EQ(c.year, 2007);
    EXPECT_EQ(c.month, 2);
    EXPECT_EQ(c.day, 24);
}

TEST(Datetime, GribDateAndTimeRoundTrip) {
    const UtcSeconds t = from_grib_date_time(20070224, 1800);
    EXPECT_EQ(t, 13568LL * 86400 + 18 * 3600);
    EXPECT_EQ(grib_date(t), 20070224);
    EXPECT_EQ(grib_time(t), 1800);
    EXPECT_THROW(from_grib_date_time(20070230, 0), DataError);
    EXPECT_THROW(from_grib_date_time(20070224, 2400), DataError);
}

TEST(Datetime, ParsesIso8601Forms) {
    EXPECT_EQ(parse_iso8601("2007-02-24", "--start"), 13568LL * 86400);
    EXPECT_EQ(parse_iso8601("2007-02-24T08:30", "--launch"), 13568LL * 86400 + 8 * 3600 + 30 * 60);
    EXPECT_EQ(parse_iso8601("2007-02-24T08:30:15Z", "--launch"), 13568LL * 86400 + 8 * 3600 + 30 * 60 + 15);
    EXPECT_EQ(format_iso8601(parse_iso8601("2016-02-29T23:59:59Z", "x")), "2016-02-29T23:59:59Z");
}

TEST(Datetime, FractionalInstantsAreWrittenToTheMillisecond) {
    // 2007-02-24T10:00:00Z is 13568 days and 10 hours after the epoch.
    const double launch = 13568.0 * 86400 + 10 * 3600;
    EXPECT_EQ(format_iso8601_ms(launch), "2007-02-24T10:00:00Z");
    EXPECT_EQ(format_iso8601_ms(launch + 10.5), "2007-02-24T10:00:10.500Z");
    EXPECT_EQ(format_iso8601_ms(launch + 3599.0004), "2007-02-24T10:59:59Z");
    EXPECT_EQ(format_iso8601_ms(launch + 59.9996), "2007-02-24T10:01:00Z");  // rounds up into the next minute
    EXPECT_EQ(format_iso8601_ms(launch + 86400.042), "2007-02-25T10:00:00.042Z");
    EXPECT_EQ(format_iso8601_ms(-0.25), "1969-12-31T23:59:59.750Z");
    EXPECT_DOUBLE_EQ(parse_iso8601_fractional("2007-02-24T10:00:10.500Z", "x"), launch + 10.5);
    EXPECT_DOUBLE_EQ(parse_iso8601_fractional("2007-02-24T10:00:10Z", "x"), launch + 10.0);
    EXPECT_NEAR(parse_iso8601_fractional("2007-02-25T10:00:00.042Z", "x"), launch + 86400.042, 1e-6);
    for (const char* bad : {"2007-02-24T10:00.5Z", "2007-02-24T10:00:10.Z", "2007-02-24T10:00:10.5x", "2007-02-24.5"})
        EXPECT_THROW(parse_iso8601_fractional(bad, "time_utc"), DataError) << bad;
}

TEST(Datetime, RejectsMalformedTextNamingTheFlag) {
    for (const char* bad : {"2007-2-24", "2007-02-30", "24/02/2007", "2007-02-24T25:00", "2007-02-24T08", ""}) {
        try {
            parse_iso8601(bad, "--launch");
            ADD_FAILURE() << bad << " was accepted";
        } catch (const DataError& e) {
            EXPECT_NE(std::string(e.what()).find("--launch"), std::string::npos);
        }
    }
}

TEST(Datetime, MonthAndDayOfYear) {
    const UtcSeconds t = parse_iso8601("2008-12-31T12:00", "x");
    EXPECT_EQ(month_of(t), 12);
    EXPECT_EQ(day_of_year(t), 366);  // leap year
}
