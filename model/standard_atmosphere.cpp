#include "model/standard_atmosphere.hpp"

#include "core/constants.hpp"
#include "core/error.hpp"

#include <fmt/core.h>

#include <array>
#include <cmath>

namespace bdisp::model {
namespace {

struct Layer {
    double base_h_m;
    double lapse_k_m;
};

constexpr std::array<Layer, 7> layers{{
    {0.0, -0.0065},
    {11000.0, 0.0},
    {20000.0, 0.0010},
    {32000.0, 0.0028},
    {47000.0, 0.0},
    {51000.0, -0.0028},
    {71000.0, -0.0020},
}};
constexpr double top_h_m = 84852.0;

struct LayerBase {
    double t_k;
    double p_pa;
};

// Base temperature and pressure of each layer, integrated once from sea level.
std::array<LayerBase, 7> compute_bases() {
    constexpr double g0 = constants::g0_m_s2;
    constexpr double r = constants::r_air_j_kg_k;
    std::array<LayerBase, 7> b{};
    b[0] = {288.15, 101325.0};
    for (std::size_t i = 1; i < layers.size(); ++i) {
        const double dh = layers[i].base_h_m - layers[i - 1].base_h_m;
        const double l = layers[i - 1].lapse_k_m;
        const double t = b[i - 1].t_k + l * dh;
        const double p = l == 0.0 ? b[i - 1].p_pa * std::exp(-g0 * dh / (r * b[i - 1].t_k))
                                  : b[i - 1].p_pa * std::pow(b[i - 1].t_k / t, g0 / (r * l));
        b[i] = {t, p};
    }
    return b;
}

const std::array<LayerBase, 7>& bases() {
    static const std::array<LayerBase, 7> b = compute_bases();
    return b;
}

std::size_t layer_index(double h_m) {
    std::size_t i = 0;
    while (i + 1 < layers.size() && h_m >= layers[i + 1].base_h_m) ++i;
    return i;
}

}  // namespace

AtmosphereState ussa1976_at_geopotential(double h_m) {
    if (!(h_m >= -5000.0 && h_m <= top_h_m))
        throw DataError(
            fmt::format("geopotential height {} m is outside the US Standard Atmosphere "
                        "1976 range -5000..84852 m",
                        h_m));
    constexpr double g0 = constants::g0_m_s2;
    constexpr double r = constants::r_air_j_kg_k;
    const std::size_t i = layer_index(h_m);
    const LayerBase& b = bases()[i];
    const double l = layers[i].lapse_k_m;
    const double dh = h_m - layers[i].base_h_m;
    const double t = b.t_k + l * dh;
    const double p = l == 0.0 ? b.p_pa * std::exp(-g0 * dh / (r * b.t_k)) : b.p_pa * std::pow(b.t_k / t, g0 / (r * l));
    return {t, p, p / (r * t)};
}

AtmosphereState ussa1976(double altitude_m) {
    return ussa1976_at_geopotential(geopotential_height_from_geometric_m(altitude_m));
}

double ussa1976_geopotential_of_pressure(double pressure_pa) {
    if (!(pressure_pa > 0.3734 && pressure_pa <= 177000.0))
        throw DataError(fmt::format("pressure {} Pa is outside the US Standard Atmosphere 1976 range", pressure_pa));
    constexpr double g0 = constants::g0_m_s2;
    constexpr double r = constants::r_air_j_kg_k;
    std::size_t i = 0;
    while (i + 1 < layers.size() && pressure_pa <= bases()[i + 1].p_pa) ++i;
    const LayerBase& b = bases()[i];
    const double l = layers[i].lapse_k_m;
    if (l == 0.0) return layers[i].base_h_m - r * b.t_k / g0 * std::log(pressure_pa / b.p_pa);
    // Invert p = p_b (T_b/T)^(g0/(R L)): T = T_b (p/p_b)^(-R L/g0).
    const double t = b.t_k * std::pow(pressure_pa / b.p_pa, -r * l / g0);
    return layers[i].base_h_m + (t - b.t_k) / l;
}

}  // namespace bdisp::model
