#pragma once
// Offline coastlines from GSHHG (Wessel & Smith), as Debian's gmt-gshhg-low ships them: GMT's
// binned netCDF-4 files, read with libnetcdf. Used under the HTML report's map and the PNG maps.

#include <filesystem>
#include <utility>
#include <vector>

namespace bdisp::report {

/// A longitude/latitude box, degrees; west may be negative and east may exceed 180 (east > west).
struct LonLatBox {
    double west_deg = 0.0, east_deg = 0.0, south_deg = 0.0, north_deg = 0.0;
};

/// One shoreline piece: (lon_deg, lat_deg) points, longitudes continuous within [west - bin, west + 360).
using Polyline = std::vector<std::pair<double, double>>;

/// GSHHG's folder: $BDISP_GSHHG_DIR, else the one found at build time (/usr/share/gmt-gshhg).
std::filesystem::path gshhg_dir();

/// The shorelines (GSHHG levels 1 land/ocean and 2 lake/land) of every GSHHG bin that meets `box`,
/// at `resolution` 'c' (crude, 25 km), 'l' (low, 5 km) or 'i' (intermediate, 1 km). Points are
/// those of the file, unclipped (bins are 1-5 degrees wide: lines run past the box by up to one bin).
/// Throws DataError naming the file when it is missing or not a GSHHG binned file.
std::vector<Polyline> coastlines(const LonLatBox& box, char resolution = 'l');

/// The resolution that suits a map of `box`: 'i' below 8 degrees of longitude, 'l' below 60, else 'c'.
char coastline_resolution_for(const LonLatBox& box);

}  // namespace bdisp::report
