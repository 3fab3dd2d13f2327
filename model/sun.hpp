#pragma once
// Sun position for the thermal model: NOAA's general solar position equations (after
// Spencer 1971), accurate to about 0.1 degree in elevation, ample for radiative heating.

namespace bdisp::model {

struct SunPosition {
    double elevation_rad = 0.0;  ///< above the astronomical horizon (no refraction)
    double sin_elevation = 0.0;  ///< its sine, as the series gives it (before the asin)
    double declination_rad = 0.0;
    double distance_factor = 1.0;  ///< (mean distance / distance)^2: scales the solar constant
    /// d sin(elevation) / d latitude and / d longitude, per degree (SunCache::with_gradient only; 0 where
    /// the sine is clamped to +-1), the series differentiated at fixed orbital terms.
    double dsin_elevation_dlat_per_deg = 0.0, dsin_elevation_dlon_per_deg = 0.0;
};

/// The sun seen from latitude/longitude (degrees) at `time_s` (seconds since the Unix epoch, UTC).
SunPosition sun_position(double lat_deg, double lon_deg, double time_s) noexcept;

/// sun_position with its slowly varying terms (declination, equation of time, distance factor:
/// functions of the fractional year only) evaluated once per `bucket_s` of time, at the middle of
/// the bucket that holds `time_s`; the hour angle and elevation are computed at `time_s` from them. The
/// result is a function of (lat, lon, time) alone, whatever was asked before, so a simulation that
/// uses it stays deterministic. Error against sun_position, from the largest rates of the NOAA
/// series (declination 0.41 deg/day, equation of time 30 s/day) over a half-bucket h: at most
/// 0.41 deg * h/1 day in declination plus 30 s * h/1 day of time (0.25 deg/min of hour angle) in
/// hour angle, and the elevation moves by at most as much as either (|d el/d decl| and
/// |d el/d H| <= 1): 0.0018 deg for the default 10 min, well inside the formula's own 0.1 deg
/// (test SunCache.StaysWithinTheStatedBoundOfTheExactSeriesOverAYear measures it over a year). Not thread-safe: one per
/// simulation.
class SunCache {
public:
    explicit SunCache(double bucket_s = 600.0) : m_bucket_s(bucket_s) {}
    SunPosition at(double lat_deg, double lon_deg, double time_s) noexcept;
    /// at() with the derivatives of sin(elevation) in latitude and longitude (LinCov's Jacobian): with
    /// H the hour angle (dH/dlon = 1 deg per deg), d sin(el)/dlat = cos(lat) sin(decl) - sin(lat) cos(decl)
    /// cos(H) and d sin(el)/dlon = -cos(lat) cos(decl) sin(H), per radian, times pi/180.
    SunPosition with_gradient(double lat_deg, double lon_deg, double time_s) noexcept;
    /// at() from the sine and cosine of the latitude (the caller's, which it shares with other terms),
    /// without the asin: the same sin_elevation, declination and distance factor, elevation_rad NaN.
    SunPosition without_elevation(double sin_lat, double cos_lat, double lon_deg, double time_s) noexcept;

private:
    // sin_elevation (and with `gradient` its derivatives) of the bucket that holds time_s, elevation_rad NaN.
    SunPosition evaluate(double sin_lat, double cos_lat, double lon_deg, double time_s, bool gradient) noexcept;
    double m_bucket_s;
    double m_bucket_start_s = -1e300;  // start of the bucket whose terms are held
    double m_eqtime_min = 0.0;
    double m_decl_rad = 0.0;
    double m_sin_decl = 0.0;
    double m_cos_decl = 1.0;
    double m_distance_factor = 1.0;
};

}  // namespace bdisp::model
