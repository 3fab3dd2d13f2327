#include "model/float_drift.hpp"

#include "core/error.hpp"
#include "core/geodesy.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>

namespace bdisp::model {

std::vector<TrajectoryPoint> drift_at_float(const AtmosphereField& atmosphere, double launch_time_s,
                                            const TrajectoryPoint& start, double duration_s, double output_dt_s,
                                            double step_s) {
    if (!(duration_s >= 0.0) || !(output_dt_s > 0.0) || !(step_s > 0.0))
        throw DataError("the float drift needs a duration >= 0 s and positive steps");
    const double z = start.altitude_m;
    struct LatLon {
        double lat, lon;
    };
    const auto air = [&](LatLon p, double t_s) {
        try {
            return atmosphere.at(p.lat, p.lon, z, launch_time_s + t_s);
        } catch (const DataError& e) {
            throw DataError(
                fmt::format("the float drift left the atmosphere field {:.0f} s after launch: {}", t_s, e.what()));
        }
    };
    // dφ/dt = v / (M + z), dλ/dt = u / ((N + z) cos φ), degrees per second.
    const auto rate = [&](LatLon p, double t_s) {
        const AtmosphereSample a = air(p, t_s);
        return LatLon{a.v_m_s / metres_per_degree_lat(p.lat, z), a.u_m_s / metres_per_degree_lon(p.lat, z)};
    };
    const auto point = [&](LatLon p, double t_s) {
        const AtmosphereSample a = air(p, t_s);
        TrajectoryPoint q = start;
        q.time_s = t_s;
        q.lat_deg = p.lat;
        q.lon_deg = std::remainder(p.lon, 360.0);
        q.v_east_m_s = a.u_m_s;
        q.v_north_m_s = a.v_m_s;
        q.v_up_m_s = 0.0;
        q.accel_m_s2 = 0.0;
        q.t_air_k = a.temperature_k;
        q.p_air_pa = a.pressure_pa;
        q.rho_air_kg_m3 = a.density_kg_m3;
        return q;
    };
    std::vector<TrajectoryPoint> out;
    LatLon p{start.lat_deg, start.lon_deg};
    double t = start.time_s;
    const double end = start.time_s + duration_s;
    double next_output = start.time_s + output_dt_s;
    while (t < end - 1e-9) {
        const double h = std::min({step_s, end - t, next_output - t});
        const LatLon k1 = rate(p, t);
        const LatLon k2 = rate({p.lat + 0.5 * h * k1.lat, p.lon + 0.5 * h * k1.lon}, t + 0.5 * h);
        const LatLon k3 = rate({p.lat + 0.5 * h * k2.lat, p.lon + 0.5 * h * k2.lon}, t + 0.5 * h);
        const LatLon k4 = rate({p.lat + h * k3.lat, p.lon + h * k3.lon}, t + h);
        p.lat += h / 6.0 * (k1.lat + 2 * k2.lat + 2 * k3.lat + k4.lat);
        p.lon += h / 6.0 * (k1.lon + 2 * k2.lon + 2 * k3.lon + k4.lon);
        t += h;
        if (t >= next_output - 1e-9 || t >= end - 1e-9) {
            out.push_back(point(p, t));
            next_output += output_dt_s;
        }
    }
    return out;
}

}  // namespace bdisp::model
