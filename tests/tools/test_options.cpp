// The shared flag parsers of tools/options.hpp: what a bad value on the command line becomes.

#include "core/error.hpp"
#include "tools/options.hpp"

#include <gtest/gtest.h>

#include <string>

using namespace bdisp;
using namespace bdisp::tools;

namespace {
// The message a validator gives for `text`, empty when it accepts it.
std::string check(double lo, double hi, std::string text) { return number_range(lo, hi)(text); }

std::string usage_message(const std::string& text, const std::string& flag) {
    try {
        parse_time_flag(text, flag);
    } catch (const UsageError& e) {
        return e.what();
    }
    return {};
}
}  // namespace

TEST(NumberRange, AcceptsTheEndsAndWhatLiesBetween) {
    EXPECT_EQ(check(-90, 90, "-90"), "");
    EXPECT_EQ(check(-90, 90, "90"), "");
    EXPECT_EQ(check(-90, 90, "39.93"), "");
    EXPECT_EQ(check(0, 1e5, "1e3"), "");
}

TEST(NumberRange, SaysATextIsNotANumberRatherThanOutOfRange) {
    EXPECT_EQ(check(-90, 90, "abc"), "'abc' is not a number");
    EXPECT_EQ(check(-90, 90, "12abc"), "'12abc' is not a number");
    EXPECT_EQ(check(-90, 90, ""), "'' is not a number");
}

TEST(NumberRange, NamesTheRangeAndRefusesNan) {
    EXPECT_EQ(check(-90, 90, "95"), "95 is outside [-90, 90]");
    EXPECT_EQ(check(-90, 90, "nan"), "nan is outside [-90, 90]");
    EXPECT_EQ(check(0, 10, "inf"), "inf is outside [0, 10]");
}

TEST(ParseTimeFlag, GivesTheInstantOfAnIsoTime) {
    // 2007-02-24T10:00Z: 13568 days after 1970-01-01, plus 10 h.
    EXPECT_EQ(parse_time_flag("2007-02-24T10:00Z", "--launch"), 13568LL * 86400 + 10 * 3600);
}

TEST(ParseTimeFlag, ABadTimeIsAUsageErrorNamingTheFlag) {
    const std::string m = usage_message("24/02/2007", "--launch");
    EXPECT_NE(m.find("--launch"), std::string::npos) << m;
    EXPECT_NE(m.find("24/02/2007"), std::string::npos) << m;
}
