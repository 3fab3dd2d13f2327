#pragma once
// The physical ranges bdisp accepts for the air a balloon flies through (docs/model.md, "Physical
// ranges"). A value outside them is not weather: it is a corrupt or mistyped input, refused with the
// field named before it reaches the integrator (a 1e308 m/s wind made the step size
// collapse and the run hang).

#include <fmt/core.h>

#include <cmath>
#include <string>
#include <string_view>

namespace bdisp {

/// A closed interval [lo, hi] with the unit it is written in ("" for a pure number).
struct PhysicalRange {
    double lo;
    double hi;
    const char* unit;

    constexpr bool contains(double x) const noexcept { return x >= lo && x <= hi; }  // false for NaN
};

namespace limits {

/// Eastward or northward wind component, m/s. The strongest winds in the troposphere and
/// stratosphere (jet-stream cores) stay near 100-130 m/s; 200 m/s leaves a margin for the upper
/// stratosphere and mesosphere of model-level forecasts.
inline constexpr PhysicalRange wind_m_s{-200.0, 200.0, "m/s"};
/// Air temperature, K. Coldest: the polar summer mesopause near 130 K (above 80 km, the top of
/// the highest model levels); warmest: the WMO record surface temperature 329.9 K (56.7 C).
inline constexpr PhysicalRange temperature_k{100.0, 350.0, "K"};
/// Air pressure, Pa. Highest: the WMO record sea-level pressure p0 = 108 480 Pa carried down to
/// the lowest altitude accepted below (altitude_m.lo = -1000 m) through an isothermal column at
/// T = 233.15 K (-40 C, the air of the continental winter anticyclones that set such records):
/// p0 exp(g0 * 1000 m / (R_air T)) = 125 599 Pa, rounded up (docs/model.md section 3.1; a column at
/// 288.15 K gives 122 135 Pa). Lowest: far below the 1 Pa of the top model level.
inline constexpr double record_sea_level_pressure_pa = 108480.0;
inline constexpr double record_high_column_temperature_k = 233.15;
inline constexpr PhysicalRange pressure_pa{1e-3, 126000.0, "Pa"};
/// Geometric altitude of a profile level above mean sea level, m: the Dead Sea shore (-430 m)
/// with a margin, up to 120 km (the top of any forecast model's levels is near 80 km).
inline constexpr PhysicalRange altitude_m{-1000.0, 120000.0, "m"};

}  // namespace limits

/// Empty when `x` lies in `range`, else the reason as a clause: "'u_m_s' is 1e+308 m/s, outside
/// the physical range -200 to 200 m/s". `name` is the field, column or key as the user wrote it.
inline std::string out_of_range_text(std::string_view name, double x, const PhysicalRange& range) {
    if (range.contains(x)) return {};
    const std::string unit = *range.unit != '\0' ? std::string(" ") + range.unit : std::string{};
    return fmt::format("'{}' is {:.6g}{}, outside the physical range {:g} to {:g}{}", name, x, unit, range.lo, range.hi,
                       unit);
}

/// Empty when the `altitude_m`, `u_m_s` and `v_m_s` of a level (model::WindLevel,
/// ProfileLevel) lie in their ranges, else the first that does not, as a clause naming it.
template <class Level>
std::string wind_level_problem(const Level& l) {
    for (std::string problem :
         {out_of_range_text("altitude_m", l.altitude_m, limits::altitude_m),
          out_of_range_text("u_m_s", l.u_m_s, limits::wind_m_s), out_of_range_text("v_m_s", l.v_m_s, limits::wind_m_s)})
        if (!problem.empty()) return problem;
    return {};
}

/// The same for a whole profile level: also its `pressure_pa` and `temperature_k`.
template <class Level>
std::string profile_level_problem(const Level& l) {
    for (std::string problem : {out_of_range_text("pressure_pa", l.pressure_pa, limits::pressure_pa),
                                out_of_range_text("temperature_k", l.temperature_k, limits::temperature_k)})
        if (!problem.empty()) return problem;
    return wind_level_problem(l);
}

}  // namespace bdisp
