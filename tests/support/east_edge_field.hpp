#pragma once
// A test atmosphere that ends east of a meridian, as a decoded forecast area ends
// (forecast::AreaAtmosphereField): the model tests of nodes that leave the air use it.

#include "core/error.hpp"
#include "model/atmosphere_field.hpp"

#include <string>

namespace bdisp::test {

/// `base` west of edge_lon_deg; east of it at() throws DataError("the trajectory leaves the test area at ...E").
class EastEdgeField final : public model::AtmosphereField {
public:
    EastEdgeField(const model::AtmosphereField& base, double edge_lon_deg)
        : m_base(base), m_edge_lon_deg(edge_lon_deg) {}
    model::AtmosphereSample at(double lat_deg, double lon_deg, double altitude_m, double time_s) const override {
        if (lon_deg > m_edge_lon_deg)
            throw DataError("the trajectory leaves the test area at " + std::to_string(lon_deg) + "E");
        return m_base.at(lat_deg, lon_deg, altitude_m, time_s);
    }

private:
    const model::AtmosphereField& m_base;
    double m_edge_lon_deg;
};

}  // namespace bdisp::test
