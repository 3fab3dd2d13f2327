#include "ingest/site_interpolator.hpp"

#include "core/constants.hpp"
#include "ingest/message_info.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

namespace bdisp::ingest {

InterpMethod parse_interp_method(const std::string& text) {
    if (text == "bilinear") return InterpMethod::bilinear;
    if (text == "nearest") return InterpMethod::nearest;
    throw DataError("the interpolation must be bilinear or nearest, not '" + text + "'");
}

const char* to_string(InterpMethod m) noexcept { return m == InterpMethod::bilinear ? "bilinear" : "nearest"; }

namespace {

using detail::get_double;
using detail::get_long;
using detail::get_string;

double norm360(double x) {
    x = std::fmod(x, 360.0);
    if (x < 0.0) x += 360.0;
    return x;
}

std::string site_text(double lat, double lon) { return fmt::format("{:.4f}N {:.4f}E", lat, lon); }

[[noreturn]] void throw_outside(const std::string& file, long index, double lat, double lon, const std::string& area) {
    throw DataError(fmt::format("the site {} is outside the area of the grid of {}, message {} ({})",
                                site_text(lat, lon), file, index, area));
}

/// A longitude axis from its first and last point and scanning direction.
struct LonAxis {
    double west_deg = 0.0;  ///< westernmost longitude
    double span_deg = 0.0;  ///< west to east extent, [0, 360]
    double dlon_deg = 0.0;
    long n = 1;
    bool global = false;

    LonAxis(double lon_first, double lon_last, long n_points, bool i_negative, double min_dlon_deg) : n(n_points) {
        span_deg = norm360(i_negative ? lon_first - lon_last : lon_last - lon_first);
        if (span_deg < 1e-9 && n > 1) span_deg = 360.0;  // first == last: a seam column repeated
        dlon_deg = n > 1 ? span_deg / static_cast<double>(n - 1) : 0.0;
        west_deg = i_negative ? lon_first - span_deg : lon_first;
        const double step = min_dlon_deg > 0.0 ? min_dlon_deg : dlon_deg;
        global = step > 0.0 && span_deg + step >= 360.0 - 1e-6;
    }
    std::string text() const { return fmt::format("lon {:g}..{:g}", west_deg, west_deg + span_deg); }

    /// Offset of the site east of the western edge, deg, or nullopt when outside.
    std::optional<double> offset(double site_lon) const {
        double s = norm360(site_lon - west_deg);
        if (global) return s;
        constexpr double tol = 1e-6;
        if (s > span_deg + tol) {
            if (360.0 - s <= tol) return 0.0;
            return std::nullopt;
        }
        return std::min(s, span_deg);
    }
};

/// The 2N Gaussian latitudes (north to south) of a grid of n_rows rows between lat1 and lat2,
/// deg, after bounding N by what those rows allow (N = 1e6 made ecCodes compute for
/// minutes, N near 2^31 allocated 32 GB). The 2N latitudes of a Gaussian grid are spaced about
/// 180/(2N) = 90/N deg apart, so rows spanning dlat = |lat1 - lat2| deg number about dlat N / 90 + 1;
/// n_rows rows allow at most N = 90 (n_rows + 1) / dlat (one row of slack for the ends). A grid
/// also has at most 2N rows (N >= n_rows / 2). Whatever the span, N is at most max_gaussian_n.
std::vector<double> gaussian_latitudes(long n, long n_rows, double lat1, double lat2, const std::string& file,
                                       long index) {
    constexpr long max_gaussian_n = 16000;  // twice the largest operational grid (O8000 / TCo7999)
    const double dlat = std::fabs(lat1 - lat2);
    long bound = max_gaussian_n;
    if (dlat > 1e-3) bound = std::min<long>(bound, static_cast<long>(std::ceil(90.0 * (n_rows + 1) / dlat)) + 1);
    if (n < 1 || 2 * n < n_rows || n > bound)
        throw DataError(
            fmt::format("{}, message {}: its Gaussian number N = {} does not fit its {} rows between "
                        "latitudes {:g} and {:g} (N must be {}..{})",
                        file, index, n, n_rows, lat1, lat2, std::max(1L, (n_rows + 1) / 2), bound));
    std::vector<double> gauss(static_cast<std::size_t>(2 * n));
    check(codes_get_gaussian_latitudes(n, gauss.data()), "cannot compute Gaussian latitudes", file, index, "N");
    return gauss;
}

/// A regular (lat-lon or Gaussian) grid's geometry.
struct RegularGrid {
    long ni = 0, nj = 0;
    bool j_consecutive = false;
    bool i_negative = false;
    std::optional<LonAxis> lon;
    std::vector<double> lats;  ///< in scanning order j = 0..nj-1
    bool polar_clamp = false;  ///< global Gaussian grid: beyond the outermost rows, use those rows

    int index(long i_we, long j) const {
        const long i = i_negative ? ni - 1 - i_we : i_we;
        return static_cast<int>(j_consecutive ? i * nj + j : j * ni + i);
    }
};

RegularGrid read_regular_grid(codes_handle* h, const std::string& grid_type, const std::string& file, long index) {
    RegularGrid g;
    g.ni = get_long(h, "Ni", file, index);
    g.nj = get_long(h, "Nj", file, index);
    if (g.ni < 1 || g.nj < 1)
        throw DataError(fmt::format("{}, message {}: bad grid size Ni={} Nj={}", file, index, g.ni, g.nj));
    if (get_long(h, "numberOfDataPoints", file, index) != g.ni * g.nj)
        throw DataError(fmt::format("{}, message {}: numberOfDataPoints differs from Ni*Nj", file, index));
    if (detail::has_key(h, "alternativeRowScanning") && get_long(h, "alternativeRowScanning", file, index) != 0)
        throw DataError(fmt::format("{}, message {}: alternative row scanning is not supported", file, index));
    g.i_negative = get_long(h, "iScansNegatively", file, index) != 0;
    const bool j_positive = get_long(h, "jScansPositively", file, index) != 0;
    g.j_consecutive = get_long(h, "jPointsAreConsecutive", file, index) != 0;
    const double lat1 = get_double(h, "latitudeOfFirstGridPointInDegrees", file, index);
    const double lat2 = get_double(h, "latitudeOfLastGridPointInDegrees", file, index);
    const double lon1 = get_double(h, "longitudeOfFirstGridPointInDegrees", file, index);
    const double lon2 = get_double(h, "longitudeOfLastGridPointInDegrees", file, index);
    g.lon.emplace(lon1, lon2, g.ni, g.i_negative, 0.0);

    g.lats.resize(static_cast<std::size_t>(g.nj));
    if (grid_type == "regular_ll") {
        // From first and last point rather than the coded increment: exact at both ends.
        for (long j = 0; j < g.nj; ++j)
            g.lats[static_cast<std::size_t>(j)] =
                g.nj > 1 ? lat1 + (lat2 - lat1) * static_cast<double>(j) / static_cast<double>(g.nj - 1) : lat1;
    } else {  // regular_gg: the rows are Gaussian latitudes between the first and the last
        const long n = get_long(h, "N", file, index);
        const std::vector<double> gauss = gaussian_latitudes(n, g.nj, lat1, lat2, file, index);
        const double lo = std::min(lat1, lat2) - 2e-3, hi = std::max(lat1, lat2) + 2e-3;  // GRIB1: millidegrees
        std::vector<double> rows;                                                         // north to south
        for (double x : gauss)
            if (x >= lo && x <= hi) rows.push_back(x);
        if (static_cast<long>(rows.size()) != g.nj)
            throw DataError(fmt::format("{}, message {}: Gaussian grid N={} has {} rows between {} and {}, not Nj={}",
                                        file, index, n, rows.size(), lat1, lat2, g.nj));
        if (j_positive) std::reverse(rows.begin(), rows.end());
        g.lats = rows;
        g.polar_clamp = g.nj == 2 * n;
    }
    return g;
}

SiteWeights bilinear_regular(codes_handle* h, const std::string& grid_type, double lat, double lon,
                             const std::string& file, long index) {
    const RegularGrid g = read_regular_grid(h, grid_type, file, index);
    const auto [lat_min_it, lat_max_it] = std::minmax_element(g.lats.begin(), g.lats.end());
    const double lat_min = *lat_min_it, lat_max = *lat_max_it;
    const std::string area = fmt::format("{} lat {:g}..{:g}, {}", grid_type, lat_max, lat_min, g.lon->text());

    const auto s = g.lon->offset(lon);
    if (!s) throw_outside(file, index, lat, lon, area);
    long ie0 = 0, ie1 = 0;
    double t = 0.0;
    if (g.ni > 1) {
        const double fi = *s / g.lon->dlon_deg;
        ie0 = std::clamp(static_cast<long>(std::floor(fi)), 0L, g.ni - 1);
        t = std::clamp(fi - static_cast<double>(ie0), 0.0, 1.0);
        if (g.lon->global) {
            ie1 = (ie0 + 1) % g.ni;
        } else if (ie0 == g.ni - 1) {
            ie1 = ie0;
            t = 0.0;
        } else {
            ie1 = ie0 + 1;
        }
    }

    constexpr double tol = 1e-6;
    double site_lat = lat;
    if (site_lat < lat_min - tol || site_lat > lat_max + tol) {
        if (!g.polar_clamp) throw_outside(file, index, lat, lon, area);
    }
    site_lat = std::clamp(site_lat, lat_min, lat_max);
    // Rows bracketing the site: j0 (weight 1-u) and j1 (weight u).
    long j0 = 0, j1 = 0;
    double u = 0.0;
    for (long j = 0; j + 1 < g.nj; ++j) {
        const double a = g.lats[static_cast<std::size_t>(j)], b = g.lats[static_cast<std::size_t>(j + 1)];
        if ((site_lat - a) * (site_lat - b) <= 0.0) {
            j0 = j;
            j1 = j + 1;
            u = a == b ? 0.0 : (site_lat - a) / (b - a);
            break;
        }
    }

    SiteWeights w;
    auto add = [&w](int idx, double weight) {
        if (weight == 0.0) return;
        for (std::size_t k = 0; k < w.index.size(); ++k)
            if (w.index[k] == idx) {
                w.weight[k] += weight;
                return;
            }
        w.index.push_back(idx);
        w.weight.push_back(weight);
    };
    add(g.index(ie0, j0), (1 - t) * (1 - u));
    add(g.index(ie1, j0), t * (1 - u));
    add(g.index(ie0, j1), (1 - t) * u);
    add(g.index(ie1, j1), t * u);
    if (w.index.empty()) add(g.index(ie0, j0), 1.0);
    w.description = fmt::format("bilinear on {} ({}x{})", grid_type, g.ni, g.nj);
    return w;
}

double great_circle_km(double lat1, double lon1, double lat2, double lon2) {
    // Haversine on a sphere of radius 6371 km: only the ranking and ratios of distances matter here.
    constexpr double r_km = 6371.0;
    const double p1 = lat1 * constants::deg_to_rad, p2 = lat2 * constants::deg_to_rad;
    const double dp = p2 - p1, dl = (lon2 - lon1) * constants::deg_to_rad;
    const double a =
        std::sin(dp / 2) * std::sin(dp / 2) + std::cos(p1) * std::cos(p2) * std::sin(dl / 2) * std::sin(dl / 2);
    return 2.0 * r_km * std::asin(std::min(1.0, std::sqrt(a)));
}

/// The (up to) 4 points around the site on a reduced grid: on each of the two rows bracketing
/// the site's latitude, the two points bracketing its longitude (the same stencil as ecCodes'
/// reduced-grid nearest search). Beyond the outermost row of a global grid, that row alone.
/// Throws DataError when the site is outside the grid's area.
struct Neighbours {
    std::vector<int> index;
    std::vector<double> lat, lon, distance_km;
};

Neighbours reduced_neighbours(codes_handle* h, const std::string& grid_type, double lat, double lon,
                              const std::string& file, long index) {
    const double lat1 = get_double(h, "latitudeOfFirstGridPointInDegrees", file, index);
    const double lat2 = get_double(h, "latitudeOfLastGridPointInDegrees", file, index);
    const double lon1 = get_double(h, "longitudeOfFirstGridPointInDegrees", file, index);
    const double lon2 = get_double(h, "longitudeOfLastGridPointInDegrees", file, index);
    if (get_long(h, "jScansPositively", file, index) != 0 || get_long(h, "iScansNegatively", file, index) != 0)
        throw DataError(
            fmt::format("{}, message {}: reduced grids scanning other than west-east, north-south are "
                        "not supported",
                        file, index));
    size_t n_pl = 0;
    check(codes_get_size(h, "pl", &n_pl), "cannot read the number of points per row", file, index, "pl");
    std::vector<long> pl(n_pl);
    check(codes_get_long_array(h, "pl", pl.data(), &n_pl), "cannot read the points per row", file, index, "pl");
    if (pl.empty()) throw DataError(fmt::format("{}, message {}: reduced grid without rows", file, index));
    const long max_pl = *std::max_element(pl.begin(), pl.end());
    const LonAxis axis(lon1, lon2, max_pl, false, 360.0 / static_cast<double>(std::max(1L, max_pl)));

    // Row latitudes, north to south.
    std::vector<double> rows;
    bool lat_global = false;
    if (grid_type == "reduced_gg") {
        const long n = get_long(h, "N", file, index);
        const std::vector<double> gauss = gaussian_latitudes(n, static_cast<long>(n_pl), lat1, lat2, file, index);
        const double lo = std::min(lat1, lat2) - 2e-3, hi = std::max(lat1, lat2) + 2e-3;
        for (double x : gauss)
            if (x >= lo && x <= hi) rows.push_back(x);
        lat_global = static_cast<long>(rows.size()) == 2 * n;
    } else {  // reduced_ll: equally spaced rows
        for (std::size_t j = 0; j < n_pl; ++j)
            rows.push_back(n_pl > 1 ? lat1 + (lat2 - lat1) * static_cast<double>(j) / static_cast<double>(n_pl - 1)
                                    : lat1);
        lat_global = std::fabs(lat1 - 90.0) < 1e-6 && std::fabs(lat2 + 90.0) < 1e-6;
    }
    if (rows.size() != n_pl)
        throw DataError(fmt::format("{}, message {}: reduced grid has {} rows in pl but {} latitudes between {} and {}",
                                    file, index, n_pl, rows.size(), lat1, lat2));
    const std::string area = fmt::format("{} lat {:g}..{:g}, {}", grid_type, rows.front(), rows.back(),
                                         axis.global ? std::string("global in lon") : axis.text());
    const double tol = 1e-6;
    if (!lat_global && (lat < rows.back() - tol || lat > rows.front() + tol))
        throw_outside(file, index, lat, lon, area);
    if (!axis.offset(lon)) throw_outside(file, index, lat, lon, area);

    std::vector<long> row_start(n_pl + 1, 0);
    for (std::size_t j = 0; j < n_pl; ++j) row_start[j + 1] = row_start[j] + pl[j];
    std::vector<std::size_t> use_rows;
    if (lat >= rows.front())
        use_rows = {0};
    else if (lat <= rows.back())
        use_rows = {n_pl - 1};
    else
        for (std::size_t j = 0; j + 1 < n_pl; ++j)
            if (lat <= rows[j] && lat >= rows[j + 1]) {
                use_rows = {j, j + 1};
                break;
            }
    Neighbours nb;
    for (std::size_t j : use_rows) {
        const long np = pl[j];
        if (np <= 0) continue;
        const double s = norm360(lon - axis.west_deg);
        long i0 = 0, i1 = 0;
        double dlon = 0.0;
        if (axis.global) {
            dlon = 360.0 / static_cast<double>(np);
            i0 = std::clamp(static_cast<long>(std::floor(s / dlon)), 0L, np - 1);
            i1 = (i0 + 1) % np;
        } else {
            dlon = np > 1 ? axis.span_deg / static_cast<double>(np - 1) : 0.0;
            i0 = np > 1 ? std::clamp(static_cast<long>(std::floor(std::min(s, axis.span_deg) / dlon)), 0L, np - 1) : 0;
            i1 = std::min(i0 + 1, np - 1);
        }
        for (long i : {i0, i1}) {
            const int idx = static_cast<int>(row_start[j] + i);
            if (std::find(nb.index.begin(), nb.index.end(), idx) != nb.index.end()) continue;
            const double plon = axis.west_deg + dlon * static_cast<double>(i);
            nb.index.push_back(idx);
            nb.lat.push_back(rows[j]);
            nb.lon.push_back(plon);
            nb.distance_km.push_back(great_circle_km(lat, lon, rows[j], plon));
        }
    }
    if (nb.index.empty())
        throw DataError(fmt::format("{}, message {}: no grid point found near the site", file, index));
    return nb;
}

Neighbours ecc_nearest(codes_handle* h, double lat, double lon, const std::string& file, long index) {
    int rc = 0;
    const CodesNearest nr(codes_grib_nearest_new(h, &rc));
    check(rc, "cannot create an ecCodes nearest-point finder", file, index);
    std::array<double, 4> lats{}, lons{}, values{}, distances{};
    std::array<int, 4> indexes{};
    size_t len = 4;
    rc = codes_grib_nearest_find(nr.get(), h, lat, lon, 0, lats.data(), lons.data(), values.data(), distances.data(),
                                 indexes.data(), &len);
    check(rc, "cannot find the grid points nearest to the site", file, index);
    Neighbours nb;
    for (std::size_t k = 0; k < len && k < 4; ++k) {
        nb.index.push_back(indexes[k]);
        nb.lat.push_back(lats[k]);
        nb.lon.push_back(lons[k]);
        nb.distance_km.push_back(distances[k]);
    }
    if (nb.index.empty())
        throw DataError(fmt::format("{}, message {}: ecCodes found no grid point near the site", file, index));
    return nb;
}

// The first of the neighbours with the smallest distance: the choice of grib_get -l LAT,LON,1.
SiteWeights nearest_of(const Neighbours& nb, const std::string& grid_type) {
    std::size_t best = 0;
    for (std::size_t k = 1; k < nb.index.size(); ++k)
        if (nb.distance_km[best] > nb.distance_km[k]) best = k;
    SiteWeights w;
    w.index = {nb.index[best]};
    w.weight = {1.0};
    w.description = fmt::format("nearest point of {} ({:.4f}N {:.4f}E, {:.3f} km)", grid_type, nb.lat[best],
                                nb.lon[best], nb.distance_km[best]);
    return w;
}

}  // namespace

SiteWeights compute_site_weights(codes_handle* h, double site_lat_deg, double site_lon_deg, InterpMethod method,
                                 const std::string& file, long index) {
    const double lat = site_lat_deg, lon = site_lon_deg;
    if (!(lat >= -90.0 && lat <= 90.0) || !std::isfinite(lon))
        throw DataError(fmt::format("site latitude {} / longitude {} out of range", lat, lon));
    const std::string grid_type = get_string(h, "gridType", file, index);
    const bool regular = grid_type == "regular_ll" || grid_type == "regular_gg";
    const bool reduced = grid_type == "reduced_gg" || grid_type == "reduced_ll";
    if (!regular && !reduced)
        throw DataError(
            fmt::format("{}, message {}: grid type {} is not supported; retrieve the fields on a "
                        "regular or reduced lat-lon or Gaussian grid (e.g. grid=0.25/0.25)",
                        file, index, grid_type));
    if (regular && method == InterpMethod::bilinear) return bilinear_regular(h, grid_type, lat, lon, file, index);

    if (regular) {
        // Nearest on a regular grid: ecCodes' own four points (what grib_get -l uses), after our
        // area check (ecCodes returns edge points for a site outside a limited area).
        (void)bilinear_regular(h, grid_type, lat, lon, file, index);
        return nearest_of(ecc_nearest(h, lat, lon, file, index), grid_type);
    }
    // Reduced grids: our own 2 x 2 stencil (ecCodes 2.28's reduced-grid nearest search writes out
    // of bounds on some grids, seen with valgrind).
    const Neighbours nb = reduced_neighbours(h, grid_type, lat, lon, file, index);
    if (method == InterpMethod::nearest) return nearest_of(nb, grid_type);
    SiteWeights w;
    // Inverse-distance (Shepard, power 2) weights; a coincident point takes all the weight.
    for (std::size_t k = 0; k < nb.index.size(); ++k) {
        if (nb.distance_km[k] < 1e-6) {
            w.index = {nb.index[k]};
            w.weight = {1.0};
            w.description = fmt::format("grid point of {}", grid_type);
            return w;
        }
    }
    double sum = 0.0;
    for (std::size_t k = 0; k < nb.index.size(); ++k) {
        const double wk = 1.0 / (nb.distance_km[k] * nb.distance_km[k]);
        w.index.push_back(nb.index[k]);
        w.weight.push_back(wk);
        sum += wk;
    }
    for (double& x : w.weight) x /= sum;
    w.description = fmt::format("inverse-distance weights over the {} nearest points of {}", w.index.size(), grid_type);
    return w;
}

SiteWeightCache::SiteWeightCache(double site_lat_deg, double site_lon_deg, InterpMethod method)
    : m_lat(site_lat_deg), m_lon(site_lon_deg), m_method(method) {}

std::shared_ptr<const SiteWeights> SiteWeightCache::weights(codes_handle* h, const std::string& grid_key,
                                                            const std::string& file, long index) {
    // The key is the grid section's bytes as bdisp read and checked them (GribMessage::grid_key),
    // not ecCodes' md5GridSection: that key read past a corrupt section 3 (hostile GRIB, docs/robustness.md).
    std::string key = grid_key;
    {
        std::lock_guard lock(m_mutex);
        auto it = m_cache.find(key);
        if (it != m_cache.end()) return it->second;
    }
    auto w = std::make_shared<const SiteWeights>(compute_site_weights(h, m_lat, m_lon, m_method, file, index));
    std::lock_guard lock(m_mutex);
    return m_cache.emplace(std::move(key), std::move(w)).first->second;
}

std::shared_ptr<const SiteWeights> SiteWeightCache::find(const std::string& grid_key) const {
    std::lock_guard lock(m_mutex);
    auto it = m_cache.find(grid_key);
    return it != m_cache.end() ? it->second : nullptr;
}

std::size_t SiteWeightCache::size() const {
    std::lock_guard lock(m_mutex);
    return m_cache.size();
}

}  // namespace bdisp::ingest
