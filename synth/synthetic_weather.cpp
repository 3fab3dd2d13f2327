#include "synth/synthetic_weather.hpp"

#include "core/constants.hpp"
#include "core/error.hpp"
#include "core/random.hpp"
#include "model/standard_atmosphere.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <array>
#include <cmath>

namespace bdisp::synth {

namespace {

constexpr double two_pi = 2.0 * constants::pi;

double smoothstep(double x) {
    x = std::clamp(x, 0.0, 1.0);
    return x * x * (3.0 - 2.0 * x);
}

// A smooth maximum: (a + b + sqrt((a - b)^2 + w^2)) / 2; rounds the tropopause kink over ~w.
double smooth_max(double a, double b, double w) { return 0.5 * (a + b + std::sqrt((a - b) * (a - b) + w * w)); }

// Standard deviations of the anomalies (SI units).
constexpr WeatherAnomalies anomaly_sigma{
    3.0,     // surface_t_k
    0.4e-3,  // lapse_k_m
    3.0,     // strat_t_k
    10.0,    // jet_speed_m_s
    1000.0,  // jet_altitude_m
    7.0,     // meridional_m_s
    6.0,     // strat_wind_m_s
    900.0,   // surface_p_pa
    0.8,     // wave_t_sin_k
    0.8,     // wave_t_cos_k
};

constexpr std::size_t n_anomalies = sizeof(WeatherAnomalies) / sizeof(double);

std::array<double, n_anomalies> as_array(const WeatherAnomalies& a) {
    return {a.surface_t_k,    a.lapse_k_m,      a.strat_t_k,    a.jet_speed_m_s, a.jet_altitude_m,
            a.meridional_m_s, a.strat_wind_m_s, a.surface_p_pa, a.wave_t_sin_k,  a.wave_t_cos_k};
}
WeatherAnomalies from_array(const std::array<double, n_anomalies>& x) {
    return {x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9]};
}

}  // namespace

Column::Column(double site_lat_deg, UtcSeconds time, const WeatherAnomalies& a)
    : m_abs_lat_deg(std::abs(site_lat_deg)), m_a(a) {
    // Season: cos of the phase from mid January; the southern hemisphere has it reversed.
    const double phase = two_pi * (day_of_year(time) - 15.0) / 365.25;
    m_season = std::cos(phase) * (site_lat_deg >= 0.0 ? 1.0 : -1.0);

    // Hydrostatic integration in geopotential height: d ln p / dH = -g0 / (R T(H)), trapezoid rule,
    // from the sea-level pressure at H = 0 upwards and downwards.
    const double top_m = 62000.0;
    const std::size_t n = static_cast<std::size_t>(std::lround((top_m - m_h0_m) / m_dh_m)) + 1;
    m_ln_p.assign(n, 0.0);
    const std::size_t i0 = static_cast<std::size_t>(std::lround(-m_h0_m / m_dh_m));
    const double k = constants::g0_m_s2 / constants::r_air_j_kg_k;
    m_ln_p[i0] = std::log(101500.0 + a.surface_p_pa);
    double inv_t_prev = 1.0 / temperature_k(0.0);
    for (std::size_t i = i0 + 1; i < n; ++i) {
        const double inv_t = 1.0 / temperature_k(m_h0_m + m_dh_m * static_cast<double>(i));
        m_ln_p[i] = m_ln_p[i - 1] - k * m_dh_m * 0.5 * (inv_t + inv_t_prev);
        inv_t_prev = inv_t;
    }
    inv_t_prev = 1.0 / temperature_k(0.0);
    for (std::size_t i = i0; i-- > 0;) {
        const double inv_t = 1.0 / temperature_k(m_h0_m + m_dh_m * static_cast<double>(i));
        m_ln_p[i] = m_ln_p[i + 1] + k * m_dh_m * 0.5 * (inv_t + inv_t_prev);
        inv_t_prev = inv_t;
    }
}

double Column::temperature_k(double h) const {
    // Troposphere: a surface temperature of the latitude and season and a lapse rate near 6.5 K/km.
    const double t_surface = 301.0 - 0.3 * m_abs_lat_deg - 0.15 * m_abs_lat_deg * m_season + m_a.surface_t_k;
    const double t_trop = t_surface + (-6.5e-3 + m_a.lapse_k_m) * h;
    // Stratosphere: USSA 1976 above 11 km, colder in winter aloft, plus an anomaly.
    const double t_strat = model::ussa1976_at_geopotential(std::max(h, 11000.0)).temperature_k -
                           8.0 * m_season * smoothstep((h - 15000.0) / 15000.0) + m_a.strat_t_k;
    // Tropopause where the two meet, rounded over ~3 K; a travelling-wave perturbation above 2 km.
    const double wave = smoothstep((h - 2000.0) / 3000.0) * (m_a.wave_t_sin_k * std::sin(two_pi * h / 7000.0) +
                                                             m_a.wave_t_cos_k * std::cos(two_pi * h / 7000.0));
    return smooth_max(t_trop, t_strat, 3.0) + wave;
}

double Column::u_m_s(double h) const {
    const double surface = 3.0 + 2.0 * m_season;
    const double jet_speed = 25.0 + 15.0 * m_season + m_a.jet_speed_m_s;
    const double jet_h = 11500.0 + m_a.jet_altitude_m;
    const double jet = jet_speed * std::exp(-std::pow((h - jet_h) / 4500.0, 2));
    // Stratospheric westerlies in winter (polar-night jet's edge), easterlies in summer.
    const double strat = (15.0 * m_season + m_a.strat_wind_m_s) * smoothstep((h - 20000.0) / 15000.0);
    return surface + jet + strat;
}

double Column::v_m_s(double h) const {
    const double jet_h = 11500.0 + m_a.jet_altitude_m;
    return m_a.meridional_m_s * std::exp(-std::pow((h - jet_h) / 6000.0, 2));
}

double Column::pressure_pa(double h) const {
    const double x = (h - m_h0_m) / m_dh_m;
    if (!(x >= 0.0 && x <= static_cast<double>(m_ln_p.size() - 1)))
        throw DataError(
            fmt::format("synthetic column asked for height {} m outside {}..{} m", h, min_height_m(), max_height_m()));
    const std::size_t i = std::min(static_cast<std::size_t>(x), m_ln_p.size() - 2);
    const double f = x - static_cast<double>(i);
    return std::exp(m_ln_p[i] + f * (m_ln_p[i + 1] - m_ln_p[i]));
}

double Column::geopotential_height_of_pressure_m(double p) const {
    const double lp = std::log(p);
    if (!(lp <= m_ln_p.front() && lp >= m_ln_p.back()))
        throw DataError(fmt::format("pressure {} Pa is outside the synthetic column", p));
    // ln p decreases with height: find the bracket by bisection.
    auto it = std::lower_bound(m_ln_p.begin(), m_ln_p.end(), lp, [](double a, double b) { return a > b; });
    std::size_t i = static_cast<std::size_t>(it - m_ln_p.begin());
    if (i == 0) i = 1;
    const double f = (lp - m_ln_p[i - 1]) / (m_ln_p[i] - m_ln_p[i - 1]);
    return m_h0_m + m_dh_m * (static_cast<double>(i - 1) + f);
}

WeatherHistory::WeatherHistory(std::uint64_t seed, UtcSeconds start, UtcSeconds end) : m_start(start) {
    const UtcSeconds slot = 6 * seconds_per_hour;
    const std::size_t n = static_cast<std::size_t>((std::max(end, start) - start) / slot) + 2;
    Rng rng(derive_seed(seed, {0x77656174 /* "weat" */, start}));
    const double phi = std::exp(-6.0 / 96.0);  // e-folding time 4 days
    const auto sigma = as_array(anomaly_sigma);
    std::array<double, n_anomalies> x{};
    for (std::size_t j = 0; j < n_anomalies; ++j) x[j] = sigma[j] * rng.normal();
    m_slots.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
        if (i > 0)
            for (std::size_t j = 0; j < n_anomalies; ++j)
                x[j] = phi * x[j] + sigma[j] * std::sqrt(1.0 - phi * phi) * rng.normal();
        m_slots.push_back(from_array(x));
    }
}

WeatherAnomalies WeatherHistory::at(UtcSeconds t) const {
    const double x = static_cast<double>(t - m_start) / (6.0 * seconds_per_hour);
    if (!(x >= 0.0 && x <= static_cast<double>(m_slots.size() - 1)))
        throw DataError("synthetic weather asked for a time outside the archive");
    const std::size_t i = std::min(static_cast<std::size_t>(x), m_slots.size() - 2);
    const double f = x - static_cast<double>(i);
    const auto a = as_array(m_slots[i]);
    const auto b = as_array(m_slots[i + 1]);
    std::array<double, n_anomalies> c{};
    for (std::size_t j = 0; j < n_anomalies; ++j) c[j] = a[j] + f * (b[j] - a[j]);
    return from_array(c);
}

}  // namespace bdisp::synth
