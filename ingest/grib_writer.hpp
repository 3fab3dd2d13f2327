#pragma once
// Encodes pressure-level fields as GRIB1 or GRIB2 messages with ecCodes, starting from ecCodes'
// own samples (no hand-made bytes). Used by `bdisp synth`.

#include "core/datetime.hpp"

#include <memory>
#include <span>
#include <string>
#include <vector>

namespace bdisp::ingest {

struct GridDefinition {
    enum class Kind { regular_ll, reduced_gg };
    Kind kind = Kind::regular_ll;
    /// regular_ll: the area (degrees; west may be negative) and the increment in degrees.
    double north_deg = 0.0, west_deg = 0.0, south_deg = 0.0, east_deg = 0.0, step_deg = 0.25;
    /// reduced_gg: the Gaussian number N of a global classic reduced Gaussian grid
    /// (one of ecCodes' samples: 32, 48, 64, 80, 96, 128, 160, 200, 256, 320, 400, 512, 640).
    long gaussian_n = 48;
};

/// The MARS description of one message.
struct MessageMeta {
    std::string type;          ///< "an" or "fc"
    UtcSeconds base_time = 0;  ///< dataDate/dataTime
    long step_h = 0;
    long param_id = 0;   ///< 129 z, 130 t, 131 u, 132 v, 156 gh
    long level_hpa = 0;  ///< isobaricInhPa
};

class GribWriter {
public:
    /// edition 1 or 2; bits_per_value 1..32 (simple packing).
    GribWriter(int edition, const GridDefinition& grid, long bits_per_value);
    ~GribWriter();
    GribWriter(GribWriter&&) noexcept;
    GribWriter& operator=(GribWriter&&) noexcept;

    /// Latitude and longitude (degrees) of each value, in the order values are given to encode().
    const std::vector<double>& latitudes_deg() const noexcept;
    const std::vector<double>& longitudes_deg() const noexcept;

    /// Encodes one message and appends its bytes to `out`.
    void encode(const MessageMeta& meta, std::span<const double> values, std::string& out);

private:
    struct Impl;
    std::unique_ptr<Impl> m_impl;
};

}  // namespace bdisp::ingest
