#pragma once
// The Monte Carlo check of Eq. (10) (the paper's Sec. IV): the ascent re-simulated with u, v, T, p
// errors drawn along altitude (or time) and a gas-mass error, the positions at the altitudes asked
// for, and how many fall inside the analytic ellipses.

#include "model/ascent_simulator.hpp"
#include "model/atmosphere_field.hpp"
#include "model/dispersion.hpp"
#include "model/error_draw.hpp"
#include "model/float_phase.hpp"

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

namespace bdisp::model {

/// The forecast atmosphere plus one Monte Carlo run's errors: u + Δu, v + Δv, T + ΔT, p + Δp at the point's
/// altitude (or time since launch); the density follows the perturbed p and T (ρ' = ρ (p'/p)(T/T')).
class ErrorDrawField final : public AtmosphereField {
public:
    ErrorDrawField(const AtmosphereField& base, const ErrorDraw& draw, double launch_time_s)
        : m_base(base), m_draw(draw), m_launch_time_s(launch_time_s) {}
    AtmosphereSample at(double lat_deg, double lon_deg, double altitude_m, double time_s) const override;
    /// The draw's samples: the errors are linear between them, so each is a kink (the base field's own
    /// kinks are not listed).
    FieldKinks kinks() const noexcept override;

private:
    const AtmosphereField& m_base;
    const ErrorDraw& m_draw;
    double m_launch_time_s;
};

/// The float phase of the Monte Carlo: each run flies its ascent to its own float, then drifts at its
/// float altitude in the forecast wind plus its float wind error, a Gauss-Markov process in time
/// (FloatWindErrorSteps) STARTED from the run's own drawn ascent error at its float altitude (the error
/// the balloon felt on arrival). docs/dispersion.md, "Through the float".
struct MonteCarloFloatOptions {
    /// The wind error at the float altitude: R0 per axis (m²/s²), τ per axis (s, > 0, +infinity allowed),
    /// the lag-0 u-v correlation. For the continuity at entry its R0 and ρ should be the ascent draw's (the
    /// models' u and v R0 and uv_correlation): the entry value is a draw of that distribution.
    FloatErrorModel model;
    /// Where the float positions are taken: these times after the NOMINAL float start (s, > 0, increasing);
    /// bdisp window's float rows are at 3600 h for h = 1..N.
    std::vector<double> after_float_s;
    double step_s = 60.0;  ///< the AR(1) grid of the wind error and the drift's RK4 step (drift_at_float)
};

struct MonteCarloOptions {
    int runs = 1000;
    std::uint64_t seed = 1;
    ErrorAxis axis = ErrorAxis::altitude;
    double draw_step_m = 50.0;        ///< altitude spacing of the drawn error samples (linear between)
    std::vector<double> altitudes_m;  ///< where positions are taken, increasing
    int threads = 2;
    /// Called after each finished run with (runs done, runs in all), serialised; may be empty.
    /// Progress only: the results do not depend on it.
    std::function<void(int, int)> on_progress;
    /// With a float phase the runs fly to float (not only to the highest altitude) and go on drifting.
    std::optional<MonteCarloFloatOptions> float_phase;
};

/// One run's positions at the asked altitudes. A run that floats (or stops) below an altitude has
/// there the position where it stopped, with reached = false; nullopt only when the run failed
/// before it had any position (an impossible drawn atmosphere at launch).
struct MonteCarloRun {
    double gas_mass_error_kg = 0.0;
    std::vector<std::optional<std::pair<double, double>>> lat_lon_deg;
    std::vector<bool> reached;            ///< per altitude: the run got there
    std::vector<double> stop_altitude_m;  ///< per altitude: where the position was taken
    std::string failure;                  ///< why the run stopped early, if it did
    // With a float phase:
    /// Per float time: the position then (at float, or still ascending), nullopt when the run had stopped
    /// before (it never reached float) or its drift failed.
    std::vector<std::optional<std::pair<double, double>>> float_lat_lon_deg;
    std::vector<bool> float_drifting;            ///< per float time: at float (true) or still ascending (false)
    std::vector<double> float_point_altitude_m;  ///< per float time: its altitude then (0 without a position)
    bool reached_float = false;
    double float_entry_time_s = 0.0;  ///< since launch, where its float criterion fired
    double float_altitude_m = 0.0;
    std::pair<double, double> float_entry_lat_lon_deg{0.0, 0.0};
    /// The wind error at entry: the run's ascent draw at its float altitude (m/s), where its float error starts.
    double float_entry_du_m_s = 0.0, float_entry_dv_m_s = 0.0;
};

/// Statistics at one altitude, offsets from the nominal (forecast) position in metres.
struct CoverageRow {
    double altitude_m = 0.0;
    int n_runs = 0;                         ///< all runs: the coverage and sample statistics count every run
    int n_reached = 0;                      ///< runs that reached the altitude
    int n_short = 0;                        ///< runs that stopped below it: evaluated where they stopped
    int n_failed = 0;                       ///< runs without any position (counted outside)
    double inside_frac = 0.0;               ///< inside the covariance ellipse at P
    double inside_frac_3sigma = 0.0;        ///< inside the covariance ellipse at k = 3 (P = 0.9889)
    double inside_frac_paper_3sigma = 0.0;  ///< inside the paper's axis-aligned ellipse at k = 3
    double inside_frac_paper = 0.0;         ///< inside the paper's axis-aligned ellipse
    double inside_frac_wind_only = 0.0;
    /// inside the gas-mass mixture's ellipse at P (centred at the mixture mean), when the dispersion has one
    std::optional<double> inside_frac_mixture;
    double sample_sigma_east_m = 0.0, sample_sigma_north_m = 0.0;  ///< RMS about the nominal position
    double sample_mean_east_m = 0.0, sample_mean_north_m = 0.0;
    double sample_correlation = 0.0;
    double analytic_sigma_east_m = 0.0, analytic_sigma_north_m = 0.0, analytic_correlation = 0.0;
    double sigma_ratio_east() const { return sample_sigma_east_m / analytic_sigma_east_m; }
    double sigma_ratio_north() const { return sample_sigma_north_m / analytic_sigma_north_m; }
};

/// Sample statistics at one float time, offsets from the nominal's drift position in metres (tangent plane
/// at the nominal point, at the nominal's float altitude).
struct FloatCoverageRow {
    double time_s = 0.0;         ///< since launch
    double after_float_s = 0.0;  ///< after the nominal float start
    int n_runs = 0;              ///< all runs
    int n_floating = 0;          ///< at float at this time
    int n_ascending = 0;         ///< still ascending: taken at their ascent position at this time
    int n_failed = 0;            ///< without a position (stopped before float, or the drift failed)
    double sample_mean_east_m = 0.0, sample_mean_north_m = 0.0;
    double sample_sigma_east_m = 0.0, sample_sigma_north_m = 0.0;  ///< RMS about the nominal (as CoverageRow's)
    double sample_std_east_m = 0.0, sample_std_north_m = 0.0;      ///< about the sample mean (n - 1)
    double sample_correlation = 0.0;                               ///< about the sample mean
};

struct MonteCarloResult {
    std::vector<std::pair<double, double>> nominal_lat_lon_deg;  ///< per altitude
    std::vector<MonteCarloRun> runs;
    std::vector<CoverageRow> rows;
    // With a float phase:
    std::optional<TrajectoryPoint> nominal_float_start;  ///< the nominal's float entry (its ascent's last point)
    std::vector<TrajectoryPoint> nominal_float;          ///< per float time: the nominal's drift position
    std::vector<FloatCoverageRow> float_rows;
};

/// Runs the Monte Carlo. `simulator` holds the nominal balloon (its gas mass is perturbed per run);
/// `nominal` the analytic dispersion of the nominal ascent with ellipses at options.altitudes_m
/// (same order). Deterministic: run i draws from (seed, i), results are stored by run index, so
/// the result is the same on any number of threads.
MonteCarloResult run_monte_carlo(const AscentSimulator& simulator, const AtmosphereField& forecast,
                                 double launch_time_s, const PropagationModels& models, const DispersionResult& nominal,
                                 const MonteCarloOptions& options);

/// The same with the analytic dispersion computed by `analytic` on the calling thread while the other
/// options.threads - 1 threads already fly runs (the runs do not depend on it; only the coverage does);
/// the calling thread then flies runs too, so that the analytic's time is shared out like a run's. Its
/// result is moved to `nominal`. Same result as the overload above on any number of threads; an
/// exception from `analytic` stops the runs and is rethrown.
MonteCarloResult run_monte_carlo(const AscentSimulator& simulator, const AtmosphereField& forecast,
                                 double launch_time_s, const PropagationModels& models,
                                 const std::function<DispersionResult()>& analytic, DispersionResult& nominal,
                                 const MonteCarloOptions& options);

/// The runs inside a target area at one altitude, beside the analytic probability.
struct TargetCoverage {
    double altitude_m = 0.0;
    long n_inside = 0;   ///< runs that reached the altitude inside the area
    long n_reached = 0;  ///< runs that reached the altitude
    long n_runs = 0;     ///< all runs; a run that did not reach the altitude counts outside
    double inside_frac = 0.0;
    std::array<double, 2> interval_95{};  ///< exact (Clopper-Pearson) 95% interval of inside_frac
    /// P(inside) of the analytic distribution and the bound on its numerical error: the gas-mass
    /// mixture's where the ellipse has one (model::mixture_probability_inside; method "mixture"), else the
    /// analytic (LinCov or Eq. 10) Gaussian centred at the nominal position (model::probability_inside;
    /// method "gaussian").
    double probability = 0.0, probability_error = 0.0;
    std::string method = "gaussian";
    /// The single Gaussian's P(inside) and its error bound, always.
    double probability_gaussian = 0.0, probability_gaussian_error = 0.0;
};

struct TargetArea;  // model/target_area.hpp

/// Per altitude of `nominal.ellipses` (the altitudes the Monte Carlo was run at, same order), the
/// fraction of ALL runs that reached the altitude inside `area` (a run that floated or stopped below
/// it counts outside: it was never there), and the analytic probability of the ellipse's Gaussian.
std::vector<TargetCoverage> target_coverage(const MonteCarloResult& mc, const DispersionResult& nominal,
                                            const TargetArea& area);

/// The analytic distribution at one float time: the single Gaussian (about the nominal point) and, where
/// there is one, the gas-mass mixture (offsets from the same nominal point).
struct FloatAnalyticRow {
    double lat_deg = 0.0, lon_deg = 0.0, altitude_m = 0.0;  ///< the nominal's position at that time
    double var_east_m2 = 0.0, var_north_m2 = 0.0, cov_east_north_m2 = 0.0;
    std::optional<MixtureEllipse> mixture;
};

/// Per float time of `mc` (TargetCoverage::altitude_m holds the nominal's float altitude), the fraction of
/// ALL runs inside `area` at that time (a run still ascending counts where it is; one without a position
/// counts outside), and, when `analytic` has a row per float time (same order), its probability (the
/// mixture's where it has one, else the Gaussian's); an empty `analytic` leaves the probabilities 0 and the
/// method "".
std::vector<TargetCoverage> float_target_coverage(const MonteCarloResult& mc,
                                                  const std::vector<FloatAnalyticRow>& analytic,
                                                  const TargetArea& area);

}  // namespace bdisp::model
