#pragma once
// The description of a zero-pressure balloon system and its flight, read from JSON
// (samples/balloon-dtft1.json; every field is listed in docs/model.md).

#include <filesystem>
#include <string>
#include <string_view>

namespace bdisp::model {

/// The lift gas as a mixture of the pure gas with air (purity = mole fraction of the pure gas).
struct LiftGas {
    std::string name = "helium";  ///< "helium" or "hydrogen"
    double purity_frac = 1.0;     ///< mole fraction of the pure gas, (0, 1]
    double r_j_kg_k = 0.0;        ///< specific gas constant of the mixture
    double cv_j_kg_k = 0.0;       ///< specific heat at constant volume of the mixture
    double cp_j_kg_k() const noexcept { return cv_j_kg_k + r_j_kg_k; }
    double gamma() const noexcept { return cp_j_kg_k() / cv_j_kg_k; }
};

/// Makes the mixture's R and c_v: molar mass M = x M_gas + (1 - x) M_air, R = R*/M, c_v mass-weighted.
/// Throws DataError for an unknown gas or a purity outside (0, 1].
LiftGas make_lift_gas(std::string_view name, double purity_frac);

/// Thin-film optical and thermal properties, bulk averaged (Farley 2005 nomenclature).
struct FilmProperties {
    double specific_heat_j_kg_k = 2092.0;  ///< polyethylene (Farley 2005)
    double solar_absorptivity = 0.024;     ///< SUNRISE I film
    double solar_transmissivity = 0.916;
    double ir_emissivity = 0.134;  ///< = IR absorptivity (Kirchhoff)
    double ir_transmissivity = 0.176;
};

/// A zero-pressure balloon system. Masses in kg, volume in m^3. M_gross (the paper's) is
/// everything but the gas: film + payload + ballast.
struct Balloon {
    std::string name;
    double launch_lat_deg = 0.0;
    double launch_lon_deg = 0.0;
    double launch_altitude_m = 0.0;  ///< above mean sea level
    double film_mass_kg = 0.0;
    double design_volume_m3 = 0.0;  ///< maximum (design) volume: venting beyond it
    double payload_mass_kg = 0.0;
    double ballast_mass_kg = 0.0;
    LiftGas gas;
    double gas_mass_kg = 0.0;             ///< M_gas at launch
    double drag_coefficient = 0.8;        ///< C_D on A = k vol^(2/3)
    double added_mass_coefficient = 0.5;  ///< virtual mass = C_a rho_air vol (sphere: 0.5)
    double geometric_factor_k = 1.2090;   ///< A_drag = k vol^(2/3); sphere pi^(1/3) (3/4)^(2/3)
    double surface_factor = 4.8360;       ///< film area = f vol^(2/3); sphere (36 pi)^(1/3)
    FilmProperties film;
    /// Multiplier on the internal natural-convection correlation (1 = Carlson & Horn as published).
    double internal_convection_factor = 1.0;
    double ground_albedo_frac = 0.3;     ///< diffuse planetary albedo seen from the balloon
    double ground_ir_emissivity = 0.95;  ///< emissivity of the ground for Earth IR

    /// M_gross = film + payload + ballast (kg).
    double gross_mass_kg() const noexcept { return film_mass_kg + payload_mass_kg + ballast_mass_kg; }
    /// Free lift fraction at launch with gas and air at the same temperature and pressure:
    /// f = (M_gas (R_gas/R_air - 1) - M_gross) / M_gross.
    double free_lift_frac() const noexcept;
};

/// The gas mass (kg) that gives free lift fraction `f` to a gross mass `gross_mass_kg`:
/// M_gas = (1 + f) M_gross / (R_gas/R_air - 1).
double gas_mass_for_free_lift(double gross_mass_kg, double free_lift_frac, const LiftGas& gas);

/// Parses a balloon description from JSON text; `source` names the file in messages.
/// Unknown keys, missing or impossible values (negative mass, a balloon that cannot lift off):
/// DataError naming the field.
Balloon parse_balloon(std::string_view json_text, std::string_view source);

/// Reads and parses a balloon JSON file. Throws DataError.
Balloon load_balloon(const std::filesystem::path& path);

}  // namespace bdisp::model
