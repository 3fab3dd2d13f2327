#pragma once
// The forecast-error statistics `bdisp synth` injects: for each lead time and variable, an
// exponential autocorrelation R0 exp(-|dz|/Z) in altitude. Written as truth.json.

#include "synth/correlated_errors.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace bdisp::synth {

/// The four error variables, in the order they are drawn.
inline const std::vector<std::string> error_variables{"u", "v", "t", "p"};

struct ErrorModelTruth {
    double lead_h = 0.0;
    std::string variable;  ///< u, v (m/s), t (K), p (Pa, at fixed altitude)
    double r0 = 0.0;       ///< variance, the variable's SI unit squared
    double z_m = 0.0;      ///< correlation length Z, m
};

struct ErrorTruth {
    std::vector<ErrorModelTruth> models;
    /// How the errors of different forecasts are correlated in time (the same for every lead and
    /// variable; docs/synth.md). truth.json: "time_correlation".
    TimeCorrelation time;

    /// The model of one lead and variable; throws DataError naming both when absent.
    const ErrorModelTruth& find(double lead_h, const std::string& variable) const;

    /// Realistic defaults for IFS HRES (docs/synth.md): vector-wind RMS error 1.3 + 0.085 L m/s
    /// (L in hours; ECMWF's 2015 WMO report gives 3.3, 7.4, 12.3 m/s at 24, 72, 120 h at 250 hPa),
    /// split equally between u and v; T: 0.5 + 0.012 L K; p at fixed altitude: 8 + 0.25 L Pa;
    /// Z: 1500 + 10 L m (u, v), 1200 + 8 L m (T), 3000 + 20 L m (p).
    static ErrorTruth defaults(const std::vector<long>& leads_h);

    /// Reads the `models` array of a truth.json-like file; every model needs lead_h, variable,
    /// r0 >= 0 and z_m > 0; an optional "time_correlation" object ({"independent": bool, "tau_h",
    /// "tau_base_h"}, hours >= 0) replaces the default time structure. Throws DataError naming the
    /// file and the entry.
    static ErrorTruth read(const std::filesystem::path& path);

    nlohmann::json models_json() const;
    nlohmann::json time_json() const;
};

}  // namespace bdisp::synth
