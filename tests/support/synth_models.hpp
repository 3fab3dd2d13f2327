#pragma once
// The default error statistics of `bdisp synth` at lead 18 h (docs/synth.md), as the model tests of
// LinCov and the gas-mass mixture use them.

#include "model/error_propagation.hpp"

namespace bdisp::test {

/// Wind RMS 1.3 + 0.085 L split over u and v, T 0.5 + 0.012 L K, p 8 + 0.25 L Pa at L = 18 h, with
/// their lengths; the gas-mass error sigma_M (kg) as given.
inline model::PropagationModels synth_lead18_models(double sigma_gas_mass_kg) {
    const double l = 18, w = 1.3 + 0.085 * l, t = 0.5 + 0.012 * l, p = 8 + 0.25 * l;
    model::PropagationModels m;
    m.u = {w * w / 2, 1500 + 10 * l};
    m.v = {w * w / 2, 1500 + 10 * l};
    m.t = {t * t, 1200 + 8 * l};
    m.p = {p * p, 3000 + 20 * l};
    m.sigma_gas_mass_kg = sigma_gas_mass_kg;
    return m;
}

}  // namespace bdisp::test
