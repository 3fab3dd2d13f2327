#include "model/balloon.hpp"

#include "core/constants.hpp"
#include "core/error.hpp"
#include "core/physical_limits.hpp"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>

namespace bdisp::model {
namespace {

constexpr double r_universal = 8314.32;     // J/(kmol K), USSA 1976
constexpr double molar_mass_air = 28.9644;  // kg/kmol, USSA 1976
constexpr double cv_air_j_kg_k = 717.6;     // c_p 1004.7 - R 287.05

struct PureGas {
    const char* name;
    double r_j_kg_k;
    double cv_j_kg_k;
};
// Helium: Farley (2005). Hydrogen: R = R*/2.01588, c_v = 10.16 kJ/(kg K) near 250 K.
constexpr PureGas pure_gases[] = {{"helium", constants::r_helium_j_kg_k, 3121.5}, {"hydrogen", 4124.5, 10160.0}};

class Reader {
public:
    Reader(const nlohmann::json& j, std::string_view source) : m_j(j), m_source(source) {}

    /// The number `key`, which must lie in `range` (the fallback when absent is not checked).
    double number(const char* key, const PhysicalRange& range, std::optional<double> fallback = std::nullopt) {
        m_seen.insert(key);
        if (!m_j.contains(key)) {
            if (fallback) return *fallback;
            throw DataError(fmt::format("{}: the field '{}' is missing", m_source, key));
        }
        const auto& v = m_j.at(key);
        if (!v.is_number())
            throw DataError(fmt::format("{}: the field '{}' must be a number, not {}", m_source, key, v.dump()));
        const double x = v.get<double>();
        if (!std::isfinite(x)) throw DataError(fmt::format("{}: the field '{}' is not finite", m_source, key));
        if (const std::string problem = out_of_range_text(key, x, range); !problem.empty())
            throw DataError(fmt::format("{}: the field {}", m_source, problem));
        return x;
    }
    std::optional<double> optional_number(const char* key, const PhysicalRange& range) {
        if (!m_j.contains(key)) {
            m_seen.insert(key);
            return std::nullopt;
        }
        return number(key, range);
    }
    std::string text(const char* key, std::optional<std::string> fallback = std::nullopt) {
        m_seen.insert(key);
        if (!m_j.contains(key)) {
            if (fallback) return *fallback;
            throw DataError(fmt::format("{}: the field '{}' is missing", m_source, key));
        }
        const auto& v = m_j.at(key);
        if (!v.is_string())
            throw DataError(fmt::format("{}: the field '{}' must be a string, not {}", m_source, key, v.dump()));
        return v.get<std::string>();
    }
    void check_range(const char* key, double x, double lo, double hi, bool lo_open = false) const {
        if (x < lo || x > hi || (lo_open && x == lo))
            throw DataError(fmt::format("{}: the field '{}' is {} but must be in {}{}, {}]", m_source, key, x,
                                        lo_open ? "(" : "[", lo, hi));
    }
    void check_positive(const char* key, double x) const {
        if (!(x > 0.0)) throw DataError(fmt::format("{}: the field '{}' is {} but must be positive", m_source, key, x));
    }
    void reject_unknown() const {
        for (const auto& [k, v] : m_j.items())
            if (!m_seen.count(k)) throw DataError(fmt::format("{}: unknown field '{}'", m_source, k));
    }

private:
    const nlohmann::json& m_j;
    std::string m_source;
    std::set<std::string> m_seen;
};

}  // namespace

LiftGas make_lift_gas(std::string_view name, double purity_frac) {
    const PureGas* pure = nullptr;
    for (const auto& g : pure_gases)
        if (name == g.name) pure = &g;
    if (pure == nullptr) throw DataError(fmt::format("unknown lift gas '{}' (helium or hydrogen)", name));
    if (!(purity_frac > 0.0 && purity_frac <= 1.0))
        throw DataError(fmt::format("lift gas purity {} must be in (0, 1]", purity_frac));
    const double m_pure = r_universal / pure->r_j_kg_k;
    const double m_mix = purity_frac * m_pure + (1.0 - purity_frac) * molar_mass_air;
    const double w_pure = purity_frac * m_pure / m_mix;  // mass fraction of the pure gas
    LiftGas g;
    g.name = pure->name;
    g.purity_frac = purity_frac;
    g.r_j_kg_k = purity_frac == 1.0 ? pure->r_j_kg_k : r_universal / m_mix;
    g.cv_j_kg_k = w_pure * pure->cv_j_kg_k + (1.0 - w_pure) * cv_air_j_kg_k;
    return g;
}

double Balloon::free_lift_frac() const noexcept {
    const double m_gross = gross_mass_kg();
    return (gas_mass_kg * (gas.r_j_kg_k / constants::r_air_j_kg_k - 1.0) - m_gross) / m_gross;
}

double gas_mass_for_free_lift(double gross_mass_kg, double free_lift_frac, const LiftGas& gas) {
    return (1.0 + free_lift_frac) * gross_mass_kg / (gas.r_j_kg_k / constants::r_air_j_kg_k - 1.0);
}

Balloon parse_balloon(std::string_view json_text, std::string_view source) {
    nlohmann::json j;
    // The key being parsed, so an error inside a value (1e999 overflows a double: nlohmann's
    // out_of_range.406) names the field.
    std::string last_key;
    try {
        j = nlohmann::json::parse(json_text,
                                  [&](int depth, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
                                      if (event == nlohmann::json::parse_event_t::key && depth == 1)
                                          last_key = parsed.get<std::string>();
                                      return true;
                                  });
    } catch (const nlohmann::json::out_of_range& e) {
        throw DataError(
            fmt::format("{}: the field '{}' holds a number too large for a double ({})", source, last_key, e.what()));
    } catch (const nlohmann::json::exception& e) {
        throw DataError(fmt::format("{}: not valid JSON{} ({})", source,
                                    last_key.empty() ? std::string{} : fmt::format(" after the field '{}'", last_key),
                                    e.what()));
    }
    if (!j.is_object()) throw DataError(fmt::format("{}: a balloon description must be a JSON object", source));
    // The physical range of every number (docs/model.md section 2 gives the sources): a value
    // outside is a typo or a corrupt file, refused before it reaches the simulator.
    Reader r(j, source);
    Balloon b;
    b.name = r.text("name", std::string{});
    b.launch_lat_deg = r.number("launch_lat_deg", {-90.0, 90.0, "deg"});
    b.launch_lon_deg = r.number("launch_lon_deg", {-180.0, 360.0, "deg"});
    b.launch_altitude_m = r.number("launch_altitude_m", {-430.0, 9000.0, "m"}, 0.0);

    b.film_mass_kg = r.number("film_mass_kg", {0.01, 20000.0, "kg"});
    b.design_volume_m3 = r.number("design_volume_m3", {1.0, 5e6, "m^3"});
    b.payload_mass_kg = r.number("payload_mass_kg", {0.0, 20000.0, "kg"});
    b.ballast_mass_kg = r.number("ballast_mass_kg", {0.0, 20000.0, "kg"}, 0.0);

    const std::string gas_name = r.text("gas", std::string{"helium"});
    const double purity = r.number("gas_purity_frac", {0.0, 1.0, ""}, 1.0);
    r.check_range("gas_purity_frac", purity, 0.0, 1.0, true);
    try {
        b.gas = make_lift_gas(gas_name, purity);
    } catch (const DataError& e) {
        throw DataError(fmt::format("{}: the field 'gas': {}", source, e.what()));
    }

    const auto gas_mass = r.optional_number("gas_mass_kg", {0.01, 20000.0, "kg"});
    const auto free_lift = r.optional_number("free_lift_frac", {0.0, 10.0, ""});
    if (gas_mass && free_lift)
        throw DataError(fmt::format("{}: give either 'gas_mass_kg' or 'free_lift_frac', not both", source));
    if (!gas_mass && !free_lift)
        throw DataError(fmt::format("{}: the field 'gas_mass_kg' (or 'free_lift_frac') is missing", source));
    if (gas_mass) {
        r.check_positive("gas_mass_kg", *gas_mass);
        b.gas_mass_kg = *gas_mass;
    } else {
        r.check_range("free_lift_frac", *free_lift, 0.0, 10.0, true);
        b.gas_mass_kg = gas_mass_for_free_lift(b.gross_mass_kg(), *free_lift, b.gas);
    }

    b.drag_coefficient = r.number("drag_coefficient", {0.05, 3.0, ""}, 0.8);
    b.added_mass_coefficient = r.number("added_mass_coefficient", {0.0, 2.0, ""}, 0.5);
    b.geometric_factor_k = r.number("geometric_factor_k", {0.5, 10.0, ""}, 1.2090);
    // Isoperimetric inequality: no closed surface has less area than the sphere of its volume,
    // (36 pi)^(1/3) vol^(2/3) = 4.83598 vol^(2/3).
    b.surface_factor = r.number("surface_factor", {4.835, 20.0, ""}, 4.8360);

    b.film.specific_heat_j_kg_k =
        r.number("film_specific_heat_j_kg_k", {100.0, 5000.0, "J/(kg K)"}, b.film.specific_heat_j_kg_k);
    b.film.solar_absorptivity = r.number("film_solar_absorptivity", {0.0, 1.0, ""}, b.film.solar_absorptivity);
    b.film.solar_transmissivity = r.number("film_solar_transmissivity", {0.0, 1.0, ""}, b.film.solar_transmissivity);
    if (b.film.solar_absorptivity + b.film.solar_transmissivity > 1.0)
        throw DataError(fmt::format("{}: 'film_solar_absorptivity' + 'film_solar_transmissivity' = {} exceeds 1",
                                    source, b.film.solar_absorptivity + b.film.solar_transmissivity));
    b.film.ir_emissivity = r.number("film_ir_emissivity", {0.0, 1.0, ""}, b.film.ir_emissivity);
    b.film.ir_transmissivity = r.number("film_ir_transmissivity", {0.0, 1.0, ""}, b.film.ir_transmissivity);
    if (b.film.ir_emissivity + b.film.ir_transmissivity > 1.0)
        throw DataError(fmt::format("{}: 'film_ir_emissivity' + 'film_ir_transmissivity' = {} exceeds 1", source,
                                    b.film.ir_emissivity + b.film.ir_transmissivity));
    b.internal_convection_factor =
        r.number("internal_convection_factor", {0.0, 100.0, ""}, b.internal_convection_factor);
    b.ground_albedo_frac = r.number("ground_albedo_frac", {0.0, 1.0, ""}, b.ground_albedo_frac);
    b.ground_ir_emissivity = r.number("ground_ir_emissivity", {0.0, 1.0, ""}, b.ground_ir_emissivity);
    r.reject_unknown();

    const double f = b.free_lift_frac();
    if (!(f > 0.0))
        throw DataError(fmt::format(
            "{}: the balloon cannot lift off: 'gas_mass_kg' = {:.1f} kg of {} lifts {:.1f} kg but the gross mass "
            "(film + payload + ballast) is {:.1f} kg (free lift {:.1f}%)",
            source, b.gas_mass_kg, b.gas.name, b.gas_mass_kg * (b.gas.r_j_kg_k / constants::r_air_j_kg_k - 1.0),
            b.gross_mass_kg(), 100.0 * f));
    return b;
}

Balloon load_balloon(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw DataError(fmt::format("cannot open the balloon file '{}'", path.string()));
    std::ostringstream ss;
    ss << in.rdbuf();
    return parse_balloon(ss.str(), path.string());
}

}  // namespace bdisp::model
