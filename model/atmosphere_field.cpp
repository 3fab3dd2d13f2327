#include "model/atmosphere_field.hpp"

#include "core/constants.hpp"
#include "core/datetime.hpp"
#include "core/error.hpp"
#include "core/physical_limits.hpp"
#include "core/sorted_search.hpp"
#include "model/standard_atmosphere.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace bdisp::model {

WindProfile::WindProfile(std::vector<WindLevel> levels) : m_levels(std::move(levels)) {
    std::sort(m_levels.begin(), m_levels.end(),
              [](const WindLevel& a, const WindLevel& b) { return a.altitude_m < b.altitude_m; });
    for (std::size_t i = 0; i < m_levels.size(); ++i) {
        const auto& l = m_levels[i];
        if (const std::string problem = wind_level_problem(l); !problem.empty())
            throw DataError(fmt::format("wind profile level {}: {}", i + 1, problem));
        if (i > 0 && l.altitude_m == m_levels[i - 1].altitude_m)
            throw DataError(fmt::format("wind profile has two levels at altitude {} m", l.altitude_m));
    }
}

WindProfile WindProfile::constant(double u_m_s, double v_m_s) { return WindProfile({{0.0, u_m_s, v_m_s}}); }

WindLevel WindProfile::at(double altitude_m) const noexcept {
    if (m_levels.empty()) return {altitude_m, 0.0, 0.0};
    if (altitude_m <= m_levels.front().altitude_m) return {altitude_m, m_levels.front().u_m_s, m_levels.front().v_m_s};
    if (altitude_m >= m_levels.back().altitude_m) return {altitude_m, m_levels.back().u_m_s, m_levels.back().v_m_s};
    const auto it = std::upper_bound(m_levels.begin(), m_levels.end(), altitude_m,
                                     [](double z, const WindLevel& l) { return z < l.altitude_m; });
    const WindLevel& hi = *it;
    const WindLevel& lo = *(it - 1);
    const double w = (altitude_m - lo.altitude_m) / (hi.altitude_m - lo.altitude_m);
    return {altitude_m, lo.u_m_s + w * (hi.u_m_s - lo.u_m_s), lo.v_m_s + w * (hi.v_m_s - lo.v_m_s)};
}

AtmosphereSample StandardAtmosphereField::at(double /*lat_deg*/, double /*lon_deg*/, double altitude_m,
                                             double /*time_s*/) const {
    const AtmosphereState s = ussa1976(altitude_m);
    const WindLevel w = m_wind.at(altitude_m);
    return {w.u_m_s, w.v_m_s, s.temperature_k, s.pressure_pa, s.density_kg_m3};
}

ProfileAtmosphereField::ProfileAtmosphereField(std::vector<SiteProfile> profiles) : m_profiles(std::move(profiles)) {
    if (m_profiles.empty()) throw DataError("the atmosphere needs at least one vertical profile");
    std::sort(m_profiles.begin(), m_profiles.end(),
              [](const auto& a, const auto& b) { return a.key.valid_time() < b.key.valid_time(); });
    m_bottom_m = -std::numeric_limits<double>::infinity();
    m_top_m = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < m_profiles.size(); ++i) {
        auto& levels = m_profiles[i].levels;
        if (levels.size() < 2)
            throw DataError(
                fmt::format("vertical profile {} has {} level(s); at least 2 are needed", i + 1, levels.size()));
        if (i > 0 && m_profiles[i].key.valid_time() == m_profiles[i - 1].key.valid_time())
            throw DataError(
                fmt::format("two vertical profiles are valid at the same time ({} s)", m_profiles[i].key.valid_time()));
        std::sort(levels.begin(), levels.end(),
                  [](const auto& a, const auto& b) { return a.altitude_m < b.altitude_m; });
        for (std::size_t j = 0; j < levels.size(); ++j) {
            const auto& l = levels[j];
            if (const std::string problem = profile_level_problem(l); !problem.empty())
                throw DataError(fmt::format("the vertical profile valid at {} level {}: {}",
                                            format_iso8601(m_profiles[i].key.valid_time()), j + 1, problem));
            if (j > 0 && l.altitude_m == levels[j - 1].altitude_m)
                throw DataError(
                    fmt::format("vertical profile {} has two levels at altitude {} m", i + 1, l.altitude_m));
        }
        m_bottom_m = std::max(m_bottom_m, levels.front().altitude_m);
        m_top_m = std::min(m_top_m, levels.back().altitude_m);
        Column c;
        for (const auto& l : levels) {
            c.altitude_m.push_back(l.altitude_m);
            c.ln_p.push_back(std::log(l.pressure_pa));
        }
        // Four bins per level on average: a walk of a step or two where the levels are dense.
        c.n_bins = std::min<std::size_t>(4 * levels.size(), 1u << 16);
        c.bottom_m = levels.front().altitude_m;
        c.bins_per_m = static_cast<double>(c.n_bins) / (levels.back().altitude_m - c.bottom_m);
        for (std::size_t b = 0; b <= c.n_bins; ++b) {
            const double z = c.bottom_m + static_cast<double>(b) / c.bins_per_m;
            c.first_above.push_back(static_cast<std::uint32_t>(
                std::upper_bound(c.altitude_m.begin(), c.altitude_m.end(), z) - c.altitude_m.begin()));
        }
        m_columns.push_back(std::move(c));
        m_valid_s.push_back(static_cast<double>(m_profiles[i].key.valid_time()));
    }
}

std::size_t ProfileAtmosphereField::Column::guess(double z) const noexcept {
    const double b = (z - bottom_m) * bins_per_m;
    if (!(b > 0.0)) return 0;
    return first_above[b < static_cast<double>(n_bins) ? static_cast<std::size_t>(b) : n_bins];
}

// Linear in altitude for u, v, T and in ln p for the pressure (the log of every level taken once,
// in the constructor: one exp per sample, in at(), instead of three logs and an exp per profile).
// The bracket is std::upper_bound's, found by a walk from the column's guess (the same index).
ProfileAtmosphereField::LogSample ProfileAtmosphereField::at_profile(std::size_t i, double altitude_m) const {
    const auto& levels = m_profiles[i].levels;
    const Column& c = m_columns[i];
    const std::size_t above = upper_bound_from(c.altitude_m, altitude_m, c.guess(altitude_m));
    // altitude_m is inside [bottom, top] (checked by the caller), so lo and hi exist.
    const std::size_t k_hi = above == levels.size() ? above - 1 : above;
    const auto& hi = levels[k_hi];
    const auto& lo = levels[k_hi - 1];
    const double w = (altitude_m - lo.altitude_m) / (hi.altitude_m - lo.altitude_m);
    const auto& ln_p = c.ln_p;
    return {lo.u_m_s + w * (hi.u_m_s - lo.u_m_s), lo.v_m_s + w * (hi.v_m_s - lo.v_m_s),
            lo.temperature_k + w * (hi.temperature_k - lo.temperature_k),
            ln_p[k_hi - 1] + w * (ln_p[k_hi] - ln_p[k_hi - 1])};
}

ProfileAtmosphereField::LogSample ProfileAtmosphereField::log_sample(double altitude_m, double time_s) const {
    if (!(altitude_m >= m_bottom_m && altitude_m <= m_top_m))
        throw DataError(fmt::format("altitude {:.1f} m is outside the vertical profile ({:.1f} to {:.1f} m)",
                                    altitude_m, m_bottom_m, m_top_m));
    if (m_profiles.size() == 1 || time_s <= m_valid_s.front()) return at_profile(0, altitude_m);
    if (time_s >= m_valid_s.back()) return at_profile(m_profiles.size() - 1, altitude_m);
    std::size_t i = 1;
    while (m_valid_s[i] < time_s) ++i;
    const double w = (time_s - m_valid_s[i - 1]) / (m_valid_s[i] - m_valid_s[i - 1]);
    const LogSample a = at_profile(i - 1, altitude_m);
    const LogSample b = at_profile(i, altitude_m);
    return {a.u_m_s + w * (b.u_m_s - a.u_m_s), a.v_m_s + w * (b.v_m_s - a.v_m_s),
            a.temperature_k + w * (b.temperature_k - a.temperature_k),
            a.ln_pressure + w * (b.ln_pressure - a.ln_pressure)};
}

AtmosphereSample ProfileAtmosphereField::at(double /*lat_deg*/, double /*lon_deg*/, double altitude_m,
                                            double time_s) const {
    const LogSample l = log_sample(altitude_m, time_s);
    AtmosphereSample s;
    s.u_m_s = l.u_m_s;
    s.v_m_s = l.v_m_s;
    s.temperature_k = l.temperature_k;
    s.pressure_pa = std::exp(l.ln_pressure);
    s.density_kg_m3 = s.pressure_pa / (constants::r_air_j_kg_k * s.temperature_k);
    return s;
}

AtmosphereSample PerturbedAtmosphereField::at(double lat_deg, double lon_deg, double altitude_m, double time_s) const {
    AtmosphereSample s = m_base.at(lat_deg, lon_deg, altitude_m, time_s);
    s.temperature_k += m_dt_k;
    s.pressure_pa *= 1.0 + m_dp_frac;
    s.density_kg_m3 = s.pressure_pa / (constants::r_air_j_kg_k * s.temperature_k);
    return s;
}

double wmo_tropopause_m(const std::vector<double>& altitude_m, const std::vector<double>& temperature_k,
                        double min_altitude_m) {
    constexpr double max_lapse_k_m = 0.002;
    constexpr double depth_m = 2000.0;
    const std::size_t n = std::min(altitude_m.size(), temperature_k.size());
    for (std::size_t i = 0; i + 1 < n; ++i) {
        if (altitude_m[i] < min_altitude_m) continue;
        const double lapse = -(temperature_k[i + 1] - temperature_k[i]) / (altitude_m[i + 1] - altitude_m[i]);
        if (lapse > max_lapse_k_m) continue;
        bool ok = true;
        for (std::size_t j = i + 1; j < n && altitude_m[j] - altitude_m[i] <= depth_m; ++j) {
            const double mean = -(temperature_k[j] - temperature_k[i]) / (altitude_m[j] - altitude_m[i]);
            if (mean > max_lapse_k_m) {
                ok = false;
                break;
            }
        }
        // The 2 km layer must be inside the profile for the criterion to be decided.
        if (ok && altitude_m[n - 1] - altitude_m[i] >= depth_m) return altitude_m[i];
    }
    return std::numeric_limits<double>::quiet_NaN();
}

double wmo_tropopause_m(const AtmosphereField& field, double lat_deg, double lon_deg, double time_s, double bottom_m,
                        double top_m, double dz_m) {
    std::vector<double> z;
    std::vector<double> t;
    for (double h = bottom_m; h <= top_m + 1e-9; h += dz_m) {
        double temperature_k = 0.0;
        try {
            temperature_k = field.at(lat_deg, lon_deg, h, time_s).temperature_k;
        } catch (const DataError&) {
            break;  // the field ends here: decide on what it covers
        }
        z.push_back(h);
        t.push_back(temperature_k);
    }
    return wmo_tropopause_m(z, t);
}

}  // namespace bdisp::model
