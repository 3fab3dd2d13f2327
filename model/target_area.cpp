#include "model/target_area.hpp"

#include "core/error.hpp"
#include "core/geodesy.hpp"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <sstream>

namespace bdisp::model {
namespace {

using nlohmann::json;

class GeoJsonReader {
public:
    explicit GeoJsonReader(const std::string& source) : m_source(source) {}

    void read(const json& j, TargetArea& area) const {
        if (!j.is_object() || !j.contains("type") || !j["type"].is_string()) fail("a GeoJSON object needs a \"type\"");
        const std::string type = j["type"];
        if (type == "FeatureCollection") {
            if (!j.contains("features") || !j["features"].is_array()) fail("a FeatureCollection needs \"features\"");
            for (const json& f : j["features"]) read(f, area);
        } else if (type == "Feature") {
            if (!j.contains("geometry") || j["geometry"].is_null()) fail("a Feature has no geometry");
            read(j["geometry"], area);
        } else if (type == "Polygon") {
            area.polygons.push_back(polygon(coordinates(j)));
        } else if (type == "MultiPolygon") {
            const json& c = coordinates(j);
            for (const json& p : c) area.polygons.push_back(polygon(p));
        } else if (type == "GeometryCollection") {
            if (!j.contains("geometries") || !j["geometries"].is_array())
                fail("a GeometryCollection needs \"geometries\"");
            for (const json& g : j["geometries"]) read(g, area);
        } else {
            fail(fmt::format("a target area must be a Polygon or MultiPolygon, not a {}", type));
        }
    }

private:
    [[noreturn]] void fail(const std::string& what) const { throw DataError(fmt::format("{}: {}", m_source, what)); }

    const json& coordinates(const json& j) const {
        if (!j.contains("coordinates") || !j["coordinates"].is_array()) fail("a geometry has no \"coordinates\" array");
        return j["coordinates"];
    }

    GeoPolygon polygon(const json& rings) const {
        if (!rings.is_array() || rings.empty()) fail("a polygon needs at least its outer ring");
        GeoPolygon p;
        for (const json& r : rings) {
            if (!r.is_array() || r.size() < 4)
                fail("a polygon ring needs at least 4 positions (the first repeated at the end)");
            std::vector<LonLat> ring;
            for (const json& pos : r) {
                if (!pos.is_array() || pos.size() < 2 || !pos[0].is_number() || !pos[1].is_number())
                    fail("a position must be [longitude, latitude] in degrees");
                const LonLat q{pos[0].get<double>(), pos[1].get<double>()};
                if (!std::isfinite(q.lon_deg) || std::abs(q.lon_deg) > 360.0)
                    fail(fmt::format("longitude {} is outside [-360, 360] degrees", q.lon_deg));
                if (!std::isfinite(q.lat_deg) || std::abs(q.lat_deg) > 90.0)
                    fail(fmt::format("latitude {} is outside [-90, 90] degrees", q.lat_deg));
                ring.push_back(q);
            }
            p.rings.push_back(std::move(ring));
        }
        return p;
    }

    std::string m_source;
};

}  // namespace

TargetArea parse_target_area(const std::string& text, const std::string& source) {
    json j;
    try {
        j = json::parse(text);
    } catch (const json::exception& e) {
        throw DataError(fmt::format("{}: not valid JSON ({})", source, e.what()));
    }
    TargetArea area;
    area.source = source;
    GeoJsonReader(source).read(j, area);
    if (area.polygons.empty()) throw DataError(fmt::format("{}: holds no polygon", source));
    return area;
}

TargetArea read_target_area(const std::filesystem::path& path) {
    std::ifstream in(path);
    if (!in) throw DataError(fmt::format("cannot read the target area {}", path.string()));
    std::ostringstream s;
    s << in.rdbuf();
    return parse_target_area(s.str(), path.string());
}

std::vector<PlanarPolygon> to_tangent_plane(const TargetArea& area, double lat0_deg, double lon0_deg,
                                            double altitude_m) {
    const double kx = metres_per_degree_lon(lat0_deg, altitude_m);
    const double ky = metres_per_degree_lat(lat0_deg, altitude_m);
    const auto ring = [&](const std::vector<LonLat>& r) {
        PlanarRing out;
        out.reserve(r.size());
        for (const LonLat& p : r)
            out.emplace_back(std::remainder(p.lon_deg - lon0_deg, 360.0) * kx, (p.lat_deg - lat0_deg) * ky);
        return out;
    };
    std::vector<PlanarPolygon> out;
    for (const GeoPolygon& g : area.polygons) {
        PlanarPolygon p;
        p.outer = ring(g.rings.front());
        for (std::size_t i = 1; i < g.rings.size(); ++i) p.holes.push_back(ring(g.rings[i]));
        out.push_back(std::move(p));
    }
    return out;
}

bool contains(const TargetArea& area, double lat_deg, double lon_deg) {
    // Affine in (λ, φ) about the point itself: the point is the origin.
    return inside_polygons(to_tangent_plane(area, lat_deg, lon_deg, 0.0), 0.0, 0.0);
}

ProbabilityEstimate probability_inside(const TargetArea& area, double lat0_deg, double lon0_deg, double altitude_m,
                                       double var_east_m2, double var_north_m2, double cov_east_north_m2) {
    const PlanarGaussian g{0.0, 0.0, var_east_m2, var_north_m2, cov_east_north_m2};
    return gaussian_probability_in_polygons(to_tangent_plane(area, lat0_deg, lon0_deg, altitude_m), g);
}

ProbabilityEstimate mixture_probability_inside(const TargetArea& area, const MixtureEllipse& mixture, double lat0_deg,
                                               double lon0_deg, double altitude_m) {
    if (mixture.components.empty()) throw DataError("the gas-mass mixture has no component");
    const std::vector<PlanarPolygon> plane = to_tangent_plane(area, lat0_deg, lon0_deg, altitude_m);
    ProbabilityEstimate total;
    double w_sum = 0.0;
    for (const MixtureEllipse::Component& c : mixture.components) {
        const PlanarGaussian g{c.mean_east_m, c.mean_north_m, c.var_east_m2, c.var_north_m2, c.cov_east_north_m2};
        const ProbabilityEstimate p = gaussian_probability_in_polygons(plane, g);
        total.probability += c.weight * p.probability;
        total.error_bound += c.weight * p.error_bound;
        w_sum += c.weight;
    }
    total.probability /= w_sum;
    total.error_bound = total.error_bound / w_sum + mixture.weight_left_out;
    return total;
}

}  // namespace bdisp::model
