#pragma once
// The atmosphere a balloon flies through, behind one abstract interface so the simulator does not
// care whether the numbers come from the US Standard Atmosphere, a site profile or (later) the
// forecast GRIB fields of the ingest stage.

#include "core/site_profile.hpp"

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace bdisp::model {

/// The state of the air at one point and time, SI units. T: double, or model::Dual for the
/// derivatives of the simulator's right-hand side (model/dual.hpp).
template <class T>
struct BasicAtmosphereSample {
    T u_m_s = T(0.0);  ///< eastward wind
    T v_m_s = T(0.0);  ///< northward wind
    T temperature_k = T(0.0);
    T pressure_pa = T(0.0);
    T density_kg_m3 = T(0.0);  ///< dry air, p / (R_air T) unless the source says otherwise
};
using AtmosphereSample = BasicAtmosphereSample<double>;

/// The kinks of a field that it knows of: where its values are continuous but their derivative
/// jumps, at fixed altitudes or at fixed times. The simulator ends its integration steps just past
/// them instead of letting the error control find them by rejected steps (docs/model.md,
/// "Steps across the kinks of a field").
struct FieldKinks {
    std::span<const double> altitude_m;  ///< increasing, m
    std::span<const double> time_s;      ///< increasing; the kink times are time_s[i] + time_offset_s (Unix s)
    double time_offset_s = 0.0;
};

/// A field of air state in space and time. Implementations must be thread-safe for const use.
class AtmosphereField {
public:
    virtual ~AtmosphereField() = default;
    /// The air at latitude/longitude (degrees, WGS84), geometric altitude above mean sea level (m)
    /// and time (seconds since the Unix epoch, UTC, fractional). Throws DataError outside the field.
    virtual AtmosphereSample at(double lat_deg, double lon_deg, double altitude_m, double time_s) const = 0;
    /// The kinks the field knows of (none by default: the error control finds them). Valid as long as
    /// the field.
    virtual FieldKinks kinks() const noexcept { return {}; }
};

/// One level of a wind profile.
struct WindLevel {
    double altitude_m = 0.0;
    double u_m_s = 0.0;
    double v_m_s = 0.0;
};

/// Wind as a function of altitude only: linear between levels, constant beyond the ends.
/// An empty profile is calm air.
class WindProfile {
public:
    WindProfile() = default;
    /// Levels in any order; throws DataError on repeated altitudes or non-finite values.
    explicit WindProfile(std::vector<WindLevel> levels);
    /// A constant wind at every altitude.
    static WindProfile constant(double u_m_s, double v_m_s);
    /// (u, v) at `altitude_m`.
    WindLevel at(double altitude_m) const noexcept;
    const std::vector<WindLevel>& levels() const noexcept { return m_levels; }

private:
    std::vector<WindLevel> m_levels;
};

/// US Standard Atmosphere 1976 for T, p, rho (same everywhere, any time), with a wind profile.
class StandardAtmosphereField final : public AtmosphereField {
public:
    explicit StandardAtmosphereField(WindProfile wind = {}) : m_wind(std::move(wind)) {}
    AtmosphereSample at(double lat_deg, double lon_deg, double altitude_m, double time_s) const override;

private:
    WindProfile m_wind;
};

/// Vertical profiles at the site, one per forecast step (valid time), applied everywhere
/// horizontally (the `--profile-only` mode of the paper's site statistics). In altitude: linear
/// for u, v, T and linear in ln p for pressure; between valid times: linear in time; outside the
/// time span the nearest profile is used; outside a profile's altitude range: DataError.
/// Density is p / (R_air T).
class ProfileAtmosphereField final : public AtmosphereField {
public:
    /// At least one profile with at least two levels; levels need not be sorted. Throws DataError.
    explicit ProfileAtmosphereField(std::vector<SiteProfile> profiles);
    AtmosphereSample at(double lat_deg, double lon_deg, double altitude_m, double time_s) const override;
    /// The air with its pressure as ln(p / 1 Pa), before the one exp: what a horizontal
    /// interpolation of several profiles (linear in ln p) combines. Same errors as at().
    struct LogSample {
        double u_m_s, v_m_s, temperature_k, ln_pressure;
    };
    LogSample log_sample(double altitude_m, double time_s) const;
    /// Lowest and highest altitude covered by every profile, m.
    double bottom_m() const noexcept { return m_bottom_m; }
    double top_m() const noexcept { return m_top_m; }

private:
    // Per profile: its levels' altitudes and ln p (computed once), and where std::upper_bound lands
    // at the start of each of n_bins even bins from the lowest to the highest level: the guess that
    // finds a level bracket in a step or two (core/sorted_search.hpp) instead of a binary search.
    struct Column {
        std::vector<double> altitude_m, ln_p;
        std::vector<std::uint32_t> first_above;  // n_bins + 1 entries
        double bottom_m = 0.0, bins_per_m = 0.0;
        std::size_t n_bins = 0;
        std::size_t guess(double altitude_m) const noexcept;
    };
    LogSample at_profile(std::size_t i, double altitude_m) const;
    std::vector<SiteProfile> m_profiles;  // sorted by valid time, levels by altitude
    std::vector<Column> m_columns;        // one per profile
    std::vector<double> m_valid_s;        // valid time of every profile
    double m_bottom_m = 0.0;
    double m_top_m = 0.0;
};

/// A field with its temperature shifted by `dt_k` and its pressure scaled by (1 + `dp_frac`)
/// everywhere, density recomputed as p / (R_air T): the perturbed profiles of the numeric
/// sensitivities (Sec. III of the paper). Wind unchanged.
class PerturbedAtmosphereField final : public AtmosphereField {
public:
    PerturbedAtmosphereField(const AtmosphereField& base, double dt_k, double dp_frac)
        : m_base(base), m_dt_k(dt_k), m_dp_frac(dp_frac) {}
    AtmosphereSample at(double lat_deg, double lon_deg, double altitude_m, double time_s) const override;

private:
    const AtmosphereField& m_base;
    double m_dt_k;
    double m_dp_frac;
};

/// The WMO (1957) thermal tropopause of a temperature profile: the lowest level at which the lapse
/// rate -dT/dz falls to 2 K/km or less, provided the average lapse rate between it and every level
/// within the next 2 km above does not exceed 2 K/km. Input: altitudes (m, increasing) and
/// temperatures (K). Levels below `min_altitude_m` are not candidates (surface inversions).
/// Returns NaN when the profile has no such level.
double wmo_tropopause_m(const std::vector<double>& altitude_m, const std::vector<double>& temperature_k,
                        double min_altitude_m = 5000.0);

/// The WMO tropopause of `field` above one point at one time, sampled every `dz_m` from
/// `bottom_m` to `top_m` (or to where the field ends).
double wmo_tropopause_m(const AtmosphereField& field, double lat_deg, double lon_deg, double time_s,
                        double bottom_m = 0.0, double top_m = 40000.0, double dz_m = 50.0);

}  // namespace bdisp::model
