#include "model/sun.hpp"

#include "core/constants.hpp"
#include "core/datetime.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace bdisp::model {

namespace {

// The terms of the NOAA series that depend on the fractional year only.
struct OrbitalTerms {
    double eqtime_min, decl_rad, distance_factor;
};

OrbitalTerms orbital_terms(double time_s) noexcept {
    using constants::pi;
    const double day_s = std::floor(time_s / 86400.0) * 86400.0;
    const double hour_utc = (time_s - day_s) / 3600.0;
    const int doy = day_of_year(static_cast<UtcSeconds>(day_s));
    // Fractional year (rad), NOAA Global Monitoring Division "General Solar Position Calculations".
    const double g = 2.0 * pi / 365.0 * (doy - 1 + (hour_utc - 12.0) / 24.0);
    OrbitalTerms o;
    o.eqtime_min = 229.18 * (0.000075 + 0.001868 * std::cos(g) - 0.032077 * std::sin(g) - 0.014615 * std::cos(2 * g) -
                             0.040849 * std::sin(2 * g));
    o.decl_rad = 0.006918 - 0.399912 * std::cos(g) + 0.070257 * std::sin(g) - 0.006758 * std::cos(2 * g) +
                 0.000907 * std::sin(2 * g) - 0.002697 * std::cos(3 * g) + 0.00148 * std::sin(3 * g);
    // Spencer (1971) eccentricity correction (Duffie & Beckman's first two terms).
    o.distance_factor = 1.000110 + 0.034221 * std::cos(g) + 0.001280 * std::sin(g);
    return o;
}

double hour_of_day_utc(double time_s) noexcept { return (time_s - std::floor(time_s / 86400.0) * 86400.0) / 3600.0; }

// sin(elevation) from the hour angle: sin(el) = sin(lat) sin(decl) + cos(lat) cos(decl) cos(H), in [-1, 1];
// with `gradient`, its derivatives in latitude and longitude per degree (0 where clamped).
struct SinElevation {
    double value = 0.0, dlat_per_deg = 0.0, dlon_per_deg = 0.0;
};
SinElevation sin_elevation(double sin_lat, double cos_lat, double lon_deg, double time_s, double eqtime_min,
                           double sin_decl, double cos_decl, bool gradient = false) noexcept {
    using constants::deg_to_rad;
    const double true_solar_time_min = hour_of_day_utc(time_s) * 60.0 + eqtime_min + 4.0 * lon_deg;
    const double hour_angle = (true_solar_time_min / 4.0 - 180.0) * deg_to_rad;
    const double cos_h = std::cos(hour_angle);
    const double sin_el = sin_lat * sin_decl + cos_lat * cos_decl * cos_h;
    SinElevation s;
    s.value = std::clamp(sin_el, -1.0, 1.0);
    if (gradient && s.value == sin_el && std::abs(sin_el) < 1.0) {
        s.dlat_per_deg = (cos_lat * sin_decl - sin_lat * cos_decl * cos_h) * deg_to_rad;
        s.dlon_per_deg = -cos_lat * cos_decl * std::sin(hour_angle) * deg_to_rad;
    }
    return s;
}

}  // namespace

SunPosition sun_position(double lat_deg, double lon_deg, double time_s) noexcept {
    const OrbitalTerms o = orbital_terms(time_s);
    SunPosition s;
    const double lat = lat_deg * constants::deg_to_rad;
    s.sin_elevation = sin_elevation(std::sin(lat), std::cos(lat), lon_deg, time_s, o.eqtime_min, std::sin(o.decl_rad),
                                    std::cos(o.decl_rad))
                          .value;
    s.elevation_rad = std::asin(s.sin_elevation);
    s.declination_rad = o.decl_rad;
    s.distance_factor = o.distance_factor;
    return s;
}

SunPosition SunCache::at(double lat_deg, double lon_deg, double time_s) noexcept {
    const double lat = lat_deg * constants::deg_to_rad;
    SunPosition s = evaluate(std::sin(lat), std::cos(lat), lon_deg, time_s, false);
    s.elevation_rad = std::asin(s.sin_elevation);
    return s;
}

SunPosition SunCache::with_gradient(double lat_deg, double lon_deg, double time_s) noexcept {
    const double lat = lat_deg * constants::deg_to_rad;
    SunPosition s = evaluate(std::sin(lat), std::cos(lat), lon_deg, time_s, true);
    s.elevation_rad = std::asin(s.sin_elevation);
    return s;
}

SunPosition SunCache::without_elevation(double sin_lat, double cos_lat, double lon_deg, double time_s) noexcept {
    return evaluate(sin_lat, cos_lat, lon_deg, time_s, false);
}

SunPosition SunCache::evaluate(double sin_lat, double cos_lat, double lon_deg, double time_s, bool gradient) noexcept {
    const double start = std::floor(time_s / m_bucket_s) * m_bucket_s;
    if (start != m_bucket_start_s) {
        const OrbitalTerms o = orbital_terms(start + 0.5 * m_bucket_s);
        m_bucket_start_s = start;
        m_eqtime_min = o.eqtime_min;
        m_decl_rad = o.decl_rad;
        m_sin_decl = std::sin(o.decl_rad);
        m_cos_decl = std::cos(o.decl_rad);
        m_distance_factor = o.distance_factor;
    }
    const SinElevation e =
        sin_elevation(sin_lat, cos_lat, lon_deg, time_s, m_eqtime_min, m_sin_decl, m_cos_decl, gradient);
    SunPosition s;
    s.sin_elevation = e.value;
    s.elevation_rad = std::numeric_limits<double>::quiet_NaN();
    s.declination_rad = m_decl_rad;
    s.distance_factor = m_distance_factor;
    s.dsin_elevation_dlat_per_deg = e.dlat_per_deg;
    s.dsin_elevation_dlon_per_deg = e.dlon_per_deg;
    return s;
}

}  // namespace bdisp::model
