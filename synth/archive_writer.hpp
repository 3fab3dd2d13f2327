#pragma once
// `bdisp synth`: a GRIB archive that looks like a MARS retrieval of IFS analyses and forecasts
// around a site, with forecast errors of known statistics (docs/synth.md).

#include "core/datetime.hpp"
#include "ingest/grib_writer.hpp"
#include "synth/error_truth.hpp"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::synth {

/// The 37 pressure levels of ERA5 and of IFS pressure-level archives, hPa.
std::vector<long> era5_levels_hpa();
/// The 13 pressure levels of ECMWF open data, hPa.
std::vector<long> opendata_levels_hpa();

enum class Layout {
    per_base,   ///< an/an_YYYYMMDD_HH.grib per analysis, fc/fc_YYYYMMDD_HH.grib per run (all steps)
    mixed,      ///< YYYYMMDD.grib per day: every analysis and forecast with a base time that day
    per_param,  ///< like per_base, one file per parameter as well: split archives
};

struct SynthOptions {
    std::filesystem::path out_dir;
    double site_lat_deg = 39.93;
    double site_lon_deg = 9.70;
    UtcSeconds start = 0;  ///< first base date, 00 UTC
    int days = 0;
    int edition = 1;
    std::string height_param = "z";  ///< "z" (geopotential, m2/s2) or "gh" (geopotential height, gpm)
    std::vector<long> levels_hpa;
    ingest::GridDefinition grid;
    std::vector<long> steps_h{6, 18, 30, 42, 54, 66};
    std::vector<long> run_hours{0, 12};
    std::vector<long> analysis_hours{0, 6, 12, 18};
    Layout layout = Layout::per_base;
    std::uint64_t seed = 1;
    long bits_per_value = 16;
    bool force = false;
    bool dump_errors = false;  ///< also write errors.csv: every injected error at every level
    int threads = 2;
    ErrorTruth truth;
    /// Called after each file is written with (files written, files in all), from the encoding
    /// threads one at a time; progress only, the files do not depend on it.
    std::function<void(long, long)> on_progress;
};

struct SynthSummary {
    long n_files = 0;
    long n_messages = 0;
    std::uintmax_t n_bytes = 0;
};

/// Writes the archive and DIR/truth.json. Files are written under a temporary name and renamed,
/// so an interrupted run leaves no partial GRIB file. Throws DataError when an output exists and
/// `force` is off.
SynthSummary write_archive(const SynthOptions& options);

/// The first output of the archive that exists already (DIR/truth.json, then the GRIB files), if
/// any: what write_archive would refuse to overwrite with `force` off.
std::optional<std::filesystem::path> first_existing_output(const SynthOptions& options);

/// The atmosphere above the p error's validity: the injected pressure error is multiplied by
/// p(z)/p(36 km) above 36 km, so that the stratospheric levels keep their order (docs/synth.md).
inline constexpr double p_error_taper_altitude_m = 36000.0;

}  // namespace bdisp::synth
