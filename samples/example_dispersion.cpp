// Using bdisp's model stage as a library, without the CLI: a predictor of one's own brings its
// trajectory (here read from a CSV, but any TrajectoryTable will do) and takes the error models
// of one lead from the catalog, and gets sigma(h) and the dispersion ellipse back.
//
//   example_dispersion CATALOG.sqlite SITE LEAD_H TRAJECTORY.csv [ALTITUDE_M]
//
// Built with the project (target example_dispersion); prints sigma_E, sigma_N and the P = 0.997
// ellipse at ALTITUDE_M (default: the top of the ascent).

#include "db/catalog.hpp"
#include "db/error_models.hpp"
#include "model/dispersion.hpp"

#include <cstdio>
#include <cstdlib>
#include <exception>

int main(int argc, char** argv) {
    if (argc < 5) {
        std::fprintf(stderr, "usage: example_dispersion CATALOG SITE LEAD_H TRAJECTORY.csv [ALTITUDE_M]\n");
        return 2;
    }
    try {
        // 1. The error models of the lead: the catalog's current fits (bdisp stats).
        bdisp::db::Catalog catalog(argv[1], bdisp::db::OpenMode::read_only);
        const double lead_h = std::atof(argv[3]);
        bdisp::model::PropagationModels models;
        for (const auto& m : bdisp::db::current_error_models(catalog, argv[2], lead_h)) {
            const bdisp::model::ExponentialModel e{m.r0, m.z_m};
            if (m.variable == "u") models.u = e;
            if (m.variable == "v") models.v = e;
            if (m.variable == "t") models.t = e;
            if (m.variable == "p") models.p = e;
        }
        // 2. The trajectory, with dvz_dp, dvz_dt, dvz_dm (and gas_mass_kg for the gas-mass error).
        const bdisp::model::TrajectoryTable trajectory = bdisp::model::read_trajectory_csv(argv[4]);
        models.sigma_gas_mass_kg = trajectory.gas_mass_kg.empty() ? 0.0 : trajectory.gas_mass_kg.front() * 0.02 / 3.0;
        // 3. Eq. (10) with the east-north covariance, and the ellipse.
        bdisp::model::DispersionOptions options;
        options.probability = 0.997;
        if (argc > 5) options.altitudes_m = {std::atof(argv[5])};
        const auto result = bdisp::model::compute_dispersion(trajectory, models, options);
        for (const auto& e : result.ellipses)
            std::printf(
                "%.0f m: sigma_E %.1f m, sigma_N %.1f m, correlation %+.3f, ellipse %.0f x %.0f m at %.1f deg\n",
                e.row.altitude_m, e.row.sigma_east_m(), e.row.sigma_north_m(), e.row.correlation(),
                e.ellipse.semi_major_m, e.ellipse.semi_minor_m, e.ellipse.azimuth_deg);
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "example_dispersion: %s\n", e.what());
        return 1;
    }
}
