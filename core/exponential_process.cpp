#include "core/exponential_process.hpp"

#include "core/error.hpp"

#include <fmt/core.h>

#include <cmath>

namespace bdisp {

std::vector<double> sample_exponential_process(std::span<const double> altitudes_m, double r0, double length_m,
                                               Rng& rng) {
    if (!(r0 >= 0.0) || !(length_m > 0.0))
        throw DataError(
            fmt::format("exponential process needs R0 >= 0 and Z > 0, got R0 = {} and Z = {} m", r0, length_m));
    std::vector<double> x(altitudes_m.size());
    if (x.empty()) return x;
    const double sigma = std::sqrt(r0);
    x[0] = sigma * rng.normal();
    for (std::size_t i = 1; i < x.size(); ++i) {
        const double dz = altitudes_m[i] - altitudes_m[i - 1];
        if (!(dz > 0.0))
            throw DataError(fmt::format("exponential process needs increasing altitudes, got {} m after {} m",
                                        altitudes_m[i], altitudes_m[i - 1]));
        const double phi = std::exp(-dz / length_m);
        x[i] = phi * x[i - 1] + sigma * std::sqrt(1.0 - phi * phi) * rng.normal();
    }
    return x;
}

}  // namespace bdisp
