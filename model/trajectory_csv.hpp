#pragma once
// Reads a trajectory CSV: the output of `bdisp predict` or of a user's own predictor.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::model {

/// Columns by name (any order, extra columns ignored). Required: time_s, altitude_m, lat_deg,
/// lon_deg, v_east_m_s, v_north_m_s, v_up_m_s, t_air_k, p_air_pa. Optional: dvz_dp, dvz_dt,
/// dvz_dm (all three or none; empty when absent; an empty cell reads as NaN, as `bdisp predict`
/// leaves them at float), gas_mass_kg, time_utc (RFC 3339; launch + time_s on every row).
struct TrajectoryTable {
    std::vector<double> time_s, altitude_m, lat_deg, lon_deg, v_east_m_s, v_north_m_s, v_up_m_s, t_air_k, p_air_pa;
    std::vector<double> dvz_dp, dvz_dt, dvz_dm;
    std::vector<double> gas_mass_kg;  ///< optional column gas_mass_kg (empty when absent)
    std::vector<double> t_gas_k;      ///< optional column t_gas_k (empty when absent)
    /// The UTC instant of time_s = 0 (seconds since 1970), from the optional column time_utc
    /// (`bdisp predict` writes it); unset when absent.
    std::optional<double> launch_utc_s;
    bool has_sensitivities() const noexcept { return !dvz_dp.empty(); }
    std::size_t size() const noexcept { return altitude_m.size(); }
};

/// The table of a simulated trajectory (sensitivities empty or one per point).
struct TrajectoryPoint;
struct Sensitivity;
TrajectoryTable to_table(const std::vector<TrajectoryPoint>& points, const std::vector<Sensitivity>& sensitivities);

/// The paper's analytic sensitivities (Eqs. 11-14) along a trajectory that has none, from the
/// balloon description: gas temperature from the t_gas_k column, else equal to the air's; gas mass
/// from gas_mass_kg, else the balloon's. (Eq. 18 above the tropopause needs the film and
/// convection state of a simulation, which a bare CSV lacks: Eq. 14 is used throughout.)
struct Balloon;
void add_analytic_sensitivities(TrajectoryTable& table, const Balloon& balloon);

/// The cells of one CSV line (no quoting), blanks and a trailing CR trimmed; a trailing comma
/// gives a last empty cell.
std::vector<std::string> split_csv_line(const std::string& line);

/// Throws DataError naming the file, the row and the column at fault.
TrajectoryTable read_trajectory_csv(const std::filesystem::path& path);

/// The ascending part [first, last): from the first row with v_up_m_s > 0 (a launch from rest
/// starts at 0 m/s) up to, not including, the first later row whose altitude does not increase or
/// whose v_up_m_s <= 0 (float, or a descent).
struct RowRange {
    std::size_t first = 0, last = 0;
    std::size_t size() const noexcept { return last - first; }
};
RowRange ascending_rows(const TrajectoryTable& t);

}  // namespace bdisp::model
