#pragma once
// Horizontal interpolation of a GRIB field to the launch site: the weights of a few grid points,
// computed once per grid geometry and reused for every message on that grid.

#include "ingest/codes.hpp"

#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

namespace bdisp::ingest {

enum class InterpMethod {
    /// Bilinear in (lat, lon) on regular lat-lon and regular Gaussian grids; inverse-distance
    /// weights (1/d^2) over the 4 nearest points on reduced grids.
    bilinear,
    /// The single nearest grid point as ecCodes chooses it (equals `grib_get -l LAT,LON,1`).
    nearest,
};

/// Parses "bilinear" or "nearest"; throws DataError otherwise.
InterpMethod parse_interp_method(const std::string& text);
const char* to_string(InterpMethod m) noexcept;

/// The site value of a field is sum_k weight[k] * values[index[k]], weights summing to 1.
struct SiteWeights {
    std::vector<int> index;  ///< 0-based indexes into the message's "values" array
    std::vector<double> weight;
    std::string description;  ///< the grid and points used, for messages
};

/// Computes the weights of the site (latitude in [-90, 90] deg, longitude in either convention)
/// on the grid of message `index` of `file`. Throws DataError naming the file when the site lies
/// outside the grid's area or the grid type is not supported.
SiteWeights compute_site_weights(codes_handle* h, double site_lat_deg, double site_lon_deg, InterpMethod method,
                                 const std::string& file, long index);

/// Weights cached per grid geometry (the bytes of the grid section) for one site and method.
/// Thread-safe: decoding threads may share one cache.
class SiteWeightCache {
public:
    SiteWeightCache(double site_lat_deg, double site_lon_deg, InterpMethod method);
    /// Weights for the grid of this message, computed on first use of its geometry; grid_key
    /// identifies the geometry (GribMessage::grid_key).
    std::shared_ptr<const SiteWeights> weights(codes_handle* h, const std::string& grid_key, const std::string& file,
                                               long index);
    /// The weights of a grid seen before, or null.
    std::shared_ptr<const SiteWeights> find(const std::string& grid_key) const;
    double site_lat_deg() const noexcept { return m_lat; }
    double site_lon_deg() const noexcept { return m_lon; }
    InterpMethod method() const noexcept { return m_method; }
    std::size_t size() const;

private:
    double m_lat;
    double m_lon;
    InterpMethod m_method;
    mutable std::mutex m_mutex;
    std::unordered_map<std::string, std::shared_ptr<const SiteWeights>> m_cache;
};

}  // namespace bdisp::ingest
