#pragma once
// UTC time points as whole seconds since 1970-01-01T00:00:00Z. No time zones, no leap seconds:
// GRIB and balloon logs are UTC.

#include <cstdint>
#include <string>
#include <string_view>

namespace bdisp {

/// Seconds since the Unix epoch, UTC.
using UtcSeconds = std::int64_t;

struct CivilDate {
    int year = 1970;
    int month = 1;  ///< 1..12
    int day = 1;    ///< 1..31
};

/// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's algorithm).
std::int64_t days_from_civil(int year, int month, int day) noexcept;
/// Inverse of days_from_civil.
CivilDate civil_from_days(std::int64_t days) noexcept;

/// True when (year, month, day) is a real calendar date.
bool is_valid_date(int year, int month, int day) noexcept;

/// Time point of a GRIB (dataDate YYYYMMDD, dataTime HHMM). Throws DataError when invalid.
UtcSeconds from_grib_date_time(long data_date, long data_time);
/// GRIB dataDate (YYYYMMDD) of a time point.
long grib_date(UtcSeconds t) noexcept;
/// GRIB dataTime (HHMM) of a time point.
long grib_time(UtcSeconds t) noexcept;

/// Parses "YYYY-MM-DD", "YYYY-MM-DDTHH:MM", "YYYY-MM-DDTHH:MM:SS" with an optional trailing "Z".
/// Throws DataError naming `what` (a flag or field) and the text when it cannot.
UtcSeconds parse_iso8601(std::string_view text, std::string_view what);
/// The same forms with a fraction of a second after the seconds ("2007-02-24T10:18:38.698Z", up to
/// nine digits), as format_iso8601_ms writes them: seconds since the epoch. Throws DataError naming `what`.
double parse_iso8601_fractional(std::string_view text, std::string_view what);
/// "YYYY-MM-DDTHH:MM:SSZ".
std::string format_iso8601(UtcSeconds t);
/// An instant with a fraction of a second (seconds since the epoch, UTC), rounded to the
/// millisecond: "YYYY-MM-DDTHH:MM:SSZ" when that is a whole second, else "YYYY-MM-DDTHH:MM:SS.sssZ"
/// (RFC 3339, as Tawhiri and KML's <when> write it). The time points of a trajectory (launch + time_s).
std::string format_iso8601_ms(double t_s);
/// "YYYY-MM-DD".
std::string format_date(UtcSeconds t);

/// Month 1..12 of a time point.
int month_of(UtcSeconds t) noexcept;
/// Day of year 1..366 of a time point.
int day_of_year(UtcSeconds t) noexcept;

inline constexpr UtcSeconds seconds_per_hour = 3600;
inline constexpr UtcSeconds seconds_per_day = 86400;

}  // namespace bdisp
