#pragma once
// Site profiles of one forecast run decoded from GRIB files (the ingest stage's SiteDecoder and
// profile assembler), for the ascent simulator's model::ProfileAtmosphereField (`bdisp predict
// --forecast`). Target bdisp::forecast (links ecCodes through bdisp::ingest; bdisp::model does not).

#include "core/datetime.hpp"
#include "core/site_profile.hpp"
#include "ingest/isolated_decoder.hpp"
#include "model/atmosphere_field.hpp"

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::forecast {

/// The files `paths` name: files as given, folders walked recursively for their GRIB files
/// (ingest::grib_files_under: a GRIB extension, or no extension and GRIB at the start), so that a
/// README or a truth.json beside the forecasts is no error. `notes` (when given) gets one sentence
/// per folder that holds other files, naming them (for stderr). Throws DataError for a path that
/// does not exist and for a folder without a GRIB file, naming it.
std::vector<std::filesystem::path> forecast_files(const std::vector<std::filesystem::path>& paths,
                                                  std::vector<std::string>* notes = nullptr);

/// How the forecast files are decoded: in this process, or (`workers` set) each file in a
/// supervised worker process of the pool, as `bdisp ingest` decodes (hostile GRIB, docs/robustness.md), so that a crash
/// or a hang of ecCodes on a corrupt file is one sentence ("ecCodes crashed on message N of FILE (signal 11, SIGSEGV)",
/// "decoding FILE stopped after T s") and not the end of the process. The results are the same bit for bit. The worker
/// runs lattice_decode_handler for the lattice.
/// The reference times of the messages of forecast files, read once from their headers (the first pass of
/// every decode below) and kept for the next decode of the same files: a window decodes them again from an
/// earlier run, or over a wider area. Thread-safe. The files are taken not to change in between.
struct ReferenceScans;
std::shared_ptr<ReferenceScans> make_reference_scans();

struct ForecastDecoding {
    std::shared_ptr<const ingest::WorkerPool> workers;  ///< null: in this process
    /// Where the decodes of one command keep their first pass over the files' headers (make_reference_scans);
    /// null: each decode reads the headers itself.
    std::shared_ptr<ReferenceScans> scans;
    /// Called after each file is decoded with (files decoded, files in all); progress only.
    std::function<void(long, long)> on_file;
    /// The forecast flown: the ensemble member of this GRIB `number` (0: the deterministic or the
    /// control forecast, whatever the file's numbering of it).
    long member = 0;
};

/// The request kind of the lattice decode in a decoding worker.
inline constexpr char lattice_decode_request = 'L';

/// The worker's side of the lattice decode of one file (bdisp registers it with
/// ingest::run_decode_worker under lattice_decode_request).
ingest::WorkerHandler lattice_decode_handler();

struct ForecastProfiles {
    UtcSeconds base_time = 0;            ///< the run used
    std::vector<SiteProfile> profiles;   ///< one per step, sorted by valid time
    std::vector<UtcSeconds> other_runs;  ///< base times present but not used
    long n_files = 0;
    /// Of them, those decoded: the others hold only runs the launch cannot use, by the reference times
    /// of their messages' headers, and are not read past those.
    long n_files_read = 0;
    long n_messages = 0;
};

/// Decodes `paths` (files, or directories searched recursively) at the site, keeps the
/// forecasts of decoding.member (0: deterministic or control), and assembles the profile of every step
/// of one run: `base_time` if given, else the latest run issued at or before `launch_time`. A
/// profile whose lowest level is above `launch_altitude_m` is extended down to it (T linear from the
/// two lowest levels, wind constant, pressure hydrostatic). Throws DataError when a file cannot be
/// decoded, there is no forecast, the asked run is absent, no run precedes the launch, no step of
/// the run is complete, or the steps do not cover the launch time within `time_margin_s`.
ForecastProfiles load_forecast_profiles(const std::vector<std::filesystem::path>& paths, double lat_deg, double lon_deg,
                                        UtcSeconds launch_time, double launch_altitude_m,
                                        std::optional<UtcSeconds> base_time = std::nullopt,
                                        double time_margin_s = 3.0 * 3600.0, const ForecastDecoding& decoding = {});

/// The lattice of sites around the launch point at which the forecast is decoded for the
/// horizontally interpolated field.
struct ForecastArea {
    double half_width_deg = 3.0;  ///< latitude half-width; longitude half-width is this / cos(lat)
    double spacing_deg = 0.5;     ///< lattice spacing in latitude (longitude: this / cos(lat))
};

/// Site profiles of one forecast run on a lattice of points (latitude-major).
struct ForecastLattice {
    UtcSeconds base_time = 0;
    std::vector<double> lats_deg;  ///< increasing
    std::vector<double> lons_deg;  ///< increasing, in the launch longitude's convention
    /// One entry per lattice point (index i_lat * lons.size() + i_lon): the steps' profiles, or
    /// empty where the point is outside a grid or its profile is incomplete.
    std::vector<std::vector<SiteProfile>> sites;
    std::vector<UtcSeconds> other_runs;
    long n_files = 0;
    /// Of them, those decoded: the others hold only runs the window cannot use, by the reference times
    /// of their messages' headers, and are not read past those.
    long n_files_read = 0;
    long n_messages = 0;          ///< in the files
    long n_messages_decoded = 0;  ///< classified and read: those of the runs the decode could use
    long n_sites_missing = 0;
};

/// The lattice points that hold a profile: their box in degrees, and on which sides it reaches the
/// lattice's own edge. Where it reaches no edge, the forecast's grid (or its complete profiles) ends
/// inside the decoded area on every side, and a wider decode holds nothing more of it.
struct LatticeData {
    bool any = false;  ///< some point holds a profile (else the box is empty)
    double lat_lo_deg = 0.0, lat_hi_deg = 0.0, lon_lo_deg = 0.0, lon_hi_deg = 0.0;
    bool south_edge = false, north_edge = false, west_edge = false, east_edge = false;
    bool reaches_edge() const noexcept { return south_edge || north_edge || west_edge || east_edge; }
    /// The box is the whole lattice.
    bool whole() const noexcept { return south_edge && north_edge && west_edge && east_edge; }
};
LatticeData lattice_data(const ForecastLattice& lattice);

/// Like load_forecast_profiles, but decodes every message at every point of a lattice centred on
/// the launch site (each point interpolated from the grid by the ingest stage's site weights) so
/// that the atmosphere can be interpolated horizontally. Same run selection and errors; lattice
/// points outside the grids are left empty.
ForecastLattice load_forecast_lattice(const std::vector<std::filesystem::path>& paths, double lat_deg, double lon_deg,
                                      UtcSeconds launch_time, double launch_altitude_m,
                                      std::optional<UtcSeconds> base_time = std::nullopt, const ForecastArea& area = {},
                                      double time_margin_s = 3.0 * 3600.0, const ForecastDecoding& decoding = {});

class AreaAtmosphereField;
class ForecastLatticeSet;

/// Decodes `paths` on the lattice around (lat_deg, lon_deg) for launches from `first_launch` to
/// `last_launch` (inclusive): with `base_time` only that run; otherwise every run that is the latest
/// one issued at or before some instant of the window (the latest run at or before `first_launch`
/// and the later runs up to `last_launch`). Runs outside are classified but not decoded. Errors as
/// load_forecast_lattice; a window without a decodable run throws DataError.
ForecastLatticeSet decode_forecast_lattices(const std::vector<std::filesystem::path>& paths, double lat_deg,
                                            double lon_deg, UtcSeconds first_launch, UtcSeconds last_launch,
                                            double launch_altitude_m,
                                            std::optional<UtcSeconds> base_time = std::nullopt,
                                            const ForecastArea& area = {}, const ForecastDecoding& decoding = {});

/// The forecast runs used by the launches of a window, decoded once on one lattice (the one of
/// load_forecast_lattice) so that a sweep of launch times shares the decode: `bdisp predict` is the
/// window of one launch. A first pass reads the reference time of every message from its bytes
/// (ingest::reference_time_s); only messages of runs that some launch of the window can use (see
/// decode_forecast_lattices) get an ecCodes handle and have their values read, and only at the grid
/// points the lattice's stencils need; each run keeps one double per lattice point per message.
class ForecastLatticeSet {
public:
    /// The runs decoded, increasing.
    std::vector<UtcSeconds> runs() const;
    /// The run a launch at `launch_time` uses: the --base run when one was asked, else the latest
    /// decoded run issued at or before the launch. Throws DataError (as load_forecast_lattice).
    UtcSeconds run_for(UtcSeconds launch_time) const;
    /// The lattice of a decoded run (`run` from runs()); throws DataError for another run. Its profiles are
    /// assembled from the decoded values on first use (thread-safe), or by assemble_all.
    const ForecastLattice& lattice(UtcSeconds run) const;
    /// Assembles the profiles of every decoded run now, on up to `threads` threads (a run by one of them:
    /// the same lattices on any number). A run that cannot be assembled throws at its first use instead.
    void assemble_all(int threads) const;
    /// The horizontally interpolated field of the run `launch_time` uses, checked to cover the
    /// launch within `time_margin_s`; built on first use and shared by every launch of that run
    /// (thread-safe). Throws DataError.
    std::shared_ptr<const AreaAtmosphereField> field_for(UtcSeconds launch_time,
                                                         double time_margin_s = 3.0 * 3600.0) const;
    /// The lattice of the run `launch_time` uses, moved out of the set (for load_forecast_lattice).
    ForecastLattice take_lattice(UtcSeconds launch_time, double time_margin_s = 3.0 * 3600.0);

private:
    friend ForecastLatticeSet decode_forecast_lattices(const std::vector<std::filesystem::path>&, double, double,
                                                       UtcSeconds, UtcSeconds, double, std::optional<UtcSeconds>,
                                                       const ForecastArea&, const ForecastDecoding&);
    struct Run;
    Run& run(UtcSeconds base) const;
    std::vector<std::shared_ptr<Run>> m_runs;  // increasing base time
    std::vector<UtcSeconds> m_all_runs;        // every run seen in the files, decoded or not
    std::optional<UtcSeconds> m_base;
    std::size_t m_n_files = 0;
};

/// A forecast field interpolated in latitude and longitude (bilinear between the four lattice points
/// around the position: u, v, T linear, p linear in ln p), altitude and time (each point a
/// model::ProfileAtmosphereField). Outside the lattice, or next to an empty point: DataError "leaves the
/// forecast area", which ends a simulated flight there.
class AreaAtmosphereField final : public model::AtmosphereField {
public:
    /// Throws DataError for fewer than 2 x 2 points; an empty launch cell is not checked (at() there throws).
    explicit AreaAtmosphereField(ForecastLattice lattice);
    model::AtmosphereSample at(double lat_deg, double lon_deg, double altitude_m, double time_s) const override;
    const ForecastLattice& lattice() const noexcept { return m_lattice; }

private:
    ForecastLattice m_lattice;
    LatticeData m_data;
    std::vector<std::unique_ptr<model::ProfileAtmosphereField>> m_fields;  // null where the site is empty
};

}  // namespace bdisp::forecast
