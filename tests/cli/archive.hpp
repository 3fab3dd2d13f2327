#pragma once
// Small GRIB archives for the CLI tests, written with ecCodes from the regular_ll_pl_grib2 sample
// (16 x 31 points, 60N..0N, 0E..30E, 2-degree spacing). Every field is linear in (lat, lon), so
// its bilinear interpolation at the site is exact and the truth is the formula itself, up to the
// 16-bit simple packing (about 1e-4 of the field's range over the grid).

#include "core/datetime.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace bdisp::test {

struct ArchiveField {
    std::string kind;  ///< "an" or "fc"
    UtcSeconds base_time = 0;
    long step_h = 0;
    std::string param;  ///< t u v z
    long level_hpa = 500;
};

inline const std::vector<long> archive_levels_hpa = {1000, 850, 500, 250, 100};

/// The value of a field at (lat, lon), SI units; `offset` shifts t (a "changed file").
double archive_value(const ArchiveField& f, double lat_deg, double lon_deg, double offset = 0.0);

/// The fields of one profile: every param of `params` on every archive level.
std::vector<ArchiveField> profile_fields(const std::string& kind, UtcSeconds base, long step_h,
                                         const std::vector<std::string>& params = {"t", "u", "v", "z"});

/// Writes the fields as GRIB2 messages into `path` (replacing it).
void write_archive_file(const std::filesystem::path& path, const std::vector<ArchiveField>& fields,
                        double offset = 0.0);

/// A few days from `t0` of analyses (00, 12 UTC) and forecasts (+6, +12 h of 00 UTC), one file per
/// (kind, base, step) in sub-folders by day, as a MARS retrieval by date might be laid out; the
/// files written, in that order.
std::vector<std::filesystem::path> write_day_archive(const std::filesystem::path& dir, int days, UtcSeconds t0);

}  // namespace bdisp::test
