#pragma once
// `bdisp report`: one self-contained HTML file (Leaflet inlined, offline GSHHG coastlines, tiles
// when online) with the track, the ellipses at the asked altitudes, the launch, the predicted point
// and a target area, sigma(h), the error models with their intervals, and the Monte Carlo and
// verification figures where present.

#include "model/target_area.hpp"
#include "model/trajectory_csv.hpp"
#include "report/coastline.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::report {

/// One row of sigma.csv, the part the report draws.
struct SigmaRow {
    double altitude_m = 0.0, sigma_east_m = 0.0, sigma_north_m = 0.0;
};

/// sigma.csv (bdisp disperse): altitude_m, sigma_east_m, sigma_north_m by column name. Throws
/// DataError naming the file, row and column.
std::vector<SigmaRow> read_sigma_csv(const std::filesystem::path& path);

/// A Monte Carlo position (points.csv).
struct McPoint {
    double altitude_m = 0.0, lat_deg = 0.0, lon_deg = 0.0;
};
std::vector<McPoint> read_points_csv(const std::filesystem::path& path);

struct Image {
    std::string caption;
    std::string png;  ///< the file's bytes
};

struct ReportInput {
    std::string title;
    model::TrajectoryTable trajectory;
    nlohmann::json summary;                      ///< disperse's summary.json
    std::vector<SigmaRow> sigma;                 ///< disperse's sigma.csv
    std::optional<nlohmann::json> coverage;      ///< montecarlo's coverage.json
    std::vector<McPoint> mc_points;              ///< montecarlo's points.csv (may be empty)
    std::vector<Image> images;                   ///< PNG figures to show (sigma.png, dispersion.png, montecarlo.png)
    std::optional<nlohmann::json> verification;  ///< verify's verify.json
    std::vector<Image> verification_images;      ///< verify's reliability.png and pit.png, where present
    std::optional<model::TargetArea> target;     ///< the target area (--target), drawn on the map
    std::vector<Polyline> coastlines;            ///< offline shorelines (coastlines()); empty: none
    std::string coastline_note;                  ///< where they come from, or why there are none
};

/// The box the map shows: the track, the ellipses, the Monte Carlo points and the target area, with a margin of a
/// quarter of its size (at least 1 degree).
LonLatBox report_box(const ReportInput& in);

/// The HTML page. Colours the tests and users rely on: track #e6007e (3 px), ellipses #d62728,
/// launch #1a9641, predicted point (the highest asked altitude) #2c7bb6, target area outline #ff7f00. The page sets
/// data-bdisp-status="ok" on <body> when every layer is drawn, data-bdisp-errors on a script error, and data-bdisp-view
/// (JSON: the map's centre, zoom and container rectangle in CSS pixels) for tests. `?offline` in the URL skips the tile
/// probe.
std::string html_report(const ReportInput& in);

}  // namespace bdisp::report
