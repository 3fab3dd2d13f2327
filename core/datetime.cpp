#include "core/datetime.hpp"

#include "core/error.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <charconv>
#include <cmath>

namespace bdisp {

std::int64_t days_from_civil(int year, int month, int day) noexcept {
    const std::int64_t y = static_cast<std::int64_t>(year) - (month <= 2 ? 1 : 0);
    const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
    const std::int64_t yoe = y - era * 400;
    const std::int64_t mp = (month + 9) % 12;
    const std::int64_t doy = (153 * mp + 2) / 5 + day - 1;
    const std::int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    return era * 146097 + doe - 719468;
}

CivilDate civil_from_days(std::int64_t z) noexcept {
    z += 719468;
    const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
    const std::int64_t doe = z - era * 146097;
    const std::int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    const std::int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    const std::int64_t mp = (5 * doy + 2) / 153;
    const int d = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
    const int m = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
    const int y = static_cast<int>(yoe + era * 400 + (m <= 2 ? 1 : 0));
    return {y, m, d};
}

bool is_valid_date(int year, int month, int day) noexcept {
    if (month < 1 || month > 12 || day < 1) return false;
    static constexpr int days_in_month[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
    const int n = days_in_month[month - 1] + (month == 2 && leap ? 1 : 0);
    return day <= n;
}

UtcSeconds from_grib_date_time(long data_date, long data_time) {
    const int year = static_cast<int>(data_date / 10000);
    const int month = static_cast<int>(data_date / 100 % 100);
    const int day = static_cast<int>(data_date % 100);
    const long hour = data_time / 100;
    const long minute = data_time % 100;
    if (!is_valid_date(year, month, day) || hour < 0 || hour > 23 || minute < 0 || minute > 59)
        throw DataError(fmt::format("invalid GRIB date/time {:08d}/{:04d}", data_date, data_time));
    return days_from_civil(year, month, day) * seconds_per_day + hour * 3600 + minute * 60;
}

namespace {
std::int64_t floor_div(std::int64_t a, std::int64_t b) noexcept {
    return a / b - ((a % b != 0) && ((a < 0) != (b < 0)) ? 1 : 0);
}
}  // namespace

long grib_date(UtcSeconds t) noexcept {
    const CivilDate c = civil_from_days(floor_div(t, seconds_per_day));
    return static_cast<long>(c.year) * 10000 + c.month * 100 + c.day;
}

long grib_time(UtcSeconds t) noexcept {
    const std::int64_t s = t - floor_div(t, seconds_per_day) * seconds_per_day;
    return static_cast<long>(s / 3600 * 100 + s % 3600 / 60);
}

UtcSeconds parse_iso8601(std::string_view text, std::string_view what) {
    auto fail = [&]() -> UtcSeconds {
        throw DataError(
            fmt::format("{}: '{}' is not a UTC date and time of the form "
                        "YYYY-MM-DD[THH:MM[:SS]][Z]",
                        what, text));
    };
    std::string_view s = text;
    if (!s.empty() && (s.back() == 'Z' || s.back() == 'z')) s.remove_suffix(1);
    auto number = [&](std::size_t pos, std::size_t len, int& out) {
        if (pos + len > s.size()) return false;
        const char* b = s.data() + pos;
        auto [p, ec] = std::from_chars(b, b + len, out);
        return ec == std::errc() && p == b + len;
    };
    int y = 0, mo = 0, d = 0, h = 0, mi = 0, se = 0;
    if (s.size() < 10 || s[4] != '-' || s[7] != '-' || !number(0, 4, y) || !number(5, 2, mo) || !number(8, 2, d))
        return fail();
    if (s.size() > 10) {
        if ((s[10] != 'T' && s[10] != ' ') || s.size() < 16 || s[13] != ':' || !number(11, 2, h) || !number(14, 2, mi))
            return fail();
        if (s.size() > 16) {
            if (s.size() != 19 || s[16] != ':' || !number(17, 2, se)) return fail();
        }
    }
    if (!is_valid_date(y, mo, d) || h > 23 || mi > 59 || se > 59) return fail();
    return days_from_civil(y, mo, d) * seconds_per_day + h * 3600 + mi * 60 + se;
}

double parse_iso8601_fractional(std::string_view text, std::string_view what) {
    // "YYYY-MM-DDTHH:MM:SS.fff[Z]": the whole seconds as parse_iso8601 reads them, then the fraction.
    std::string_view s = text;
    const bool zone = !s.empty() && (s.back() == 'Z' || s.back() == 'z');
    if (zone) s.remove_suffix(1);
    const std::size_t dot = s.find('.');
    if (dot == std::string_view::npos) return static_cast<double>(parse_iso8601(text, what));
    const std::string_view fraction = s.substr(dot + 1);
    const bool digits = !fraction.empty() && fraction.size() <= 9 &&
                        std::all_of(fraction.begin(), fraction.end(), [](char c) { return c >= '0' && c <= '9'; });
    if (dot != 19 || !digits)
        throw DataError(
            fmt::format("{}: '{}' is not a UTC date and time of the form YYYY-MM-DDTHH:MM:SS[.fff][Z]", what, text));
    double f = 0.0;
    std::from_chars(fraction.data(), fraction.data() + fraction.size(), f);
    return static_cast<double>(parse_iso8601(s.substr(0, dot), what)) + f / std::pow(10.0, fraction.size());
}

std::string format_iso8601(UtcSeconds t) {
    const std::int64_t days = floor_div(t, seconds_per_day);
    const std::int64_t s = t - days * seconds_per_day;
    const CivilDate c = civil_from_days(days);
    return fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{:02d}Z", c.year, c.month, c.day, s / 3600, s % 3600 / 60,
                       s % 60);
}

std::string format_iso8601_ms(double t_s) {
    // Whole milliseconds first, so that 59.9996 s becomes the next minute rather than "60.000".
    const auto ms = static_cast<std::int64_t>(std::llround(t_s * 1000.0));
    const std::int64_t whole_s = floor_div(ms, 1000);
    const std::int64_t frac_ms = ms - whole_s * 1000;
    std::string text = format_iso8601(whole_s);
    if (frac_ms != 0) text.insert(text.size() - 1, fmt::format(".{:03d}", frac_ms));
    return text;
}

std::string format_date(UtcSeconds t) {
    const CivilDate c = civil_from_days(floor_div(t, seconds_per_day));
    return fmt::format("{:04d}-{:02d}-{:02d}", c.year, c.month, c.day);
}

int month_of(UtcSeconds t) noexcept { return civil_from_days(floor_div(t, seconds_per_day)).month; }

int day_of_year(UtcSeconds t) noexcept {
    const std::int64_t days = floor_div(t, seconds_per_day);
    const CivilDate c = civil_from_days(days);
    return static_cast<int>(days - days_from_civil(c.year, 1, 1)) + 1;
}

}  // namespace bdisp
