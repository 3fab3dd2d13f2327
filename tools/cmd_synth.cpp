#include "tools/cmd_synth.hpp"

#include "core/error.hpp"
#include "synth/archive_writer.hpp"
#include "tools/options.hpp"
#include "tools/progress.hpp"

#include <fmt/core.h>

#include <cmath>
#include <optional>
#include <sstream>

namespace bdisp::tools {

namespace {

synth::SynthOptions default_options() {
    synth::SynthOptions o;
    o.days = 30;
    return o;
}

class SynthCommand final : public Command {
public:
    SynthCommand() : Command("synth", "write a synthetic IFS-like GRIB archive with known forecast-error statistics") {
        m_app.description(
            "Writes analyses (an, step 0) and forecasts (fc) on pressure levels around a site, like a MARS\n"
            "retrieval, and DIR/truth.json with the error statistics injected: forecast = analysis + a\n"
            "zero-mean Gaussian error of u, v, T and of pressure at fixed altitude, with autocorrelation\n"
            "R0 exp(-|dz|/Z) per variable and lead time, correlated in time along a run (--tau-h) and between\n"
            "runs at the same valid time (--tau-base-h). See docs/synth.md.");
        m_app.add_option("--out", m_out, "output directory (created)")->required();
        m_app.add_option("--lat-deg,--lat", m_o.site_lat_deg, "site latitude, degrees north (default Arbatax 39.93)")
            ->check(number_range(-89.0, 89.0));
        m_app.add_option("--lon-deg,--lon", m_o.site_lon_deg, "site longitude, degrees east (default Arbatax 9.70)")
            ->check(number_range(-180.0, 360.0));
        m_app.add_option("--start", m_start, "first base date, YYYY-MM-DD (UTC)")->capture_default_str();
        m_app.add_option("--days", m_o.days, "number of days of base times")
            ->check(number_range(1, 36600))
            ->capture_default_str();
        m_app.add_option("--edition", m_o.edition, "GRIB edition")->check(CLI::IsMember({1, 2}))->capture_default_str();
        m_app
            .add_option("--height-param", m_o.height_param, "z (geopotential, m2/s2) or gh (geopotential height, gpm)")
            ->check(CLI::IsMember({"z", "gh"}))
            ->capture_default_str();
        m_app.add_option("--levels", m_levels, "era5 (37 levels 1000..1 hPa) or opendata (13 levels 1000..50 hPa)")
            ->check(CLI::IsMember({"era5", "opendata"}))
            ->capture_default_str();
        m_app.add_option("--grid", m_grid, "regular_ll or reduced_gg (global classic reduced Gaussian)")
            ->check(CLI::IsMember({"regular_ll", "reduced_gg"}))
            ->capture_default_str();
        m_app.add_option("--grid-step-deg,--grid-step", m_o.grid.step_deg, "regular_ll increment, degrees")
            ->check(number_range(0.01, 10.0))
            ->capture_default_str();
        m_app
            .add_option("--gaussian-n", m_o.grid.gaussian_n,
                        "reduced_gg Gaussian number N (an ecCodes sample: 32, 48, 64, 80, 96, 128, ...)")
            ->capture_default_str();
        m_app.add_option("--bbox-deg,--area", m_area,
                         "N/W/S/E in degrees (default: the site +-2.5 degrees, on the grid step)");
        m_app.add_option("--steps-h,--steps", m_steps, "forecast steps, hours, comma-separated")->capture_default_str();
        m_app.add_option("--run-hours", m_runs, "forecast base hours (UTC), comma-separated")->capture_default_str();
        // --runs counts Monte Carlo runs in the other commands; here it once named the base hours.
        m_app.add_option("--runs", m_old_runs)->group("");
        m_app.add_option("--analysis-hours", m_an_hours, "analysis hours (UTC), comma-separated")
            ->capture_default_str();
        m_app
            .add_option(
                "--layout", m_layout,
                "per-base (a file per analysis and per run), mixed (a file per day), per-param (split archives)")
            ->check(CLI::IsMember({"per-base", "mixed", "per-param"}))
            ->capture_default_str();
        m_app.add_option("--bits", m_o.bits_per_value, "bits per packed value (simple packing)")
            ->check(number_range(1, 32))
            ->capture_default_str();
        m_app.add_option("--seed", m_o.seed, "random seed; the same options and seed give byte-identical files")
            ->capture_default_str();
        m_app.add_option("--truth-in", m_truth_in,
                         "read the error statistics to inject from this file (truth.json format)");
        m_app.add_option("--threads", m_o.threads, "encoding threads")
            ->check(number_range(1, 64))
            ->capture_default_str();
        m_app
            .add_option("--tau-h", m_tau_h,
                        "e-folding time of the errors along a run's steps, hours (0..10000; default 36, or the "
                        "--truth-in file's)")
            ->check(number_range(0.0, 10000.0));
        m_app
            .add_option("--tau-base-h", m_tau_base_h,
                        "e-folding time of the errors between runs of different base times at the same valid time, "
                        "hours (0..10000; default 48)")
            ->check(number_range(0.0, 10000.0));
        m_app.add_flag("--independent-errors", m_independent,
                       "draw every forecast's errors independently (no time correlation, as archives were before the "
                       "errors were correlated in time)");
        m_app.add_flag("--dump-errors", m_o.dump_errors, "also write DIR/errors.csv with every injected error value");
        m_app.add_flag("--force", m_o.force, "overwrite an existing archive in DIR");
        m_progress.add_options(m_app);
    }

    int run() override {
        if (!m_truth_in.empty()) m_o.truth = synth::ErrorTruth::read(m_truth_in);
        if (m_tau_h) m_o.truth.time.tau_h = *m_tau_h;
        if (m_tau_base_h) m_o.truth.time.tau_base_h = *m_tau_base_h;
        if (m_independent) m_o.truth.time.independent = true;
        if (!m_o.force)
            if (const auto existing = synth::first_existing_output(m_o))
                throw DataError(fmt::format("{} exists; use --force to overwrite the archive", existing->string()));
        ProgressLine line("synth", m_progress.enabled());
        if (line.enabled()) m_o.on_progress = [&line](long done, long total) { line.count(done, total, "files"); };
        const synth::SynthSummary s = synth::write_archive(m_o);
        line.finish();
        say("wrote {} files, {} messages, {:.1f} MB to {}", s.n_files, s.n_messages,
            static_cast<double>(s.n_bytes) / 1e6, m_o.out_dir.string());
        return 0;
    }

protected:
    void validate() override {
        m_o.out_dir = m_out;
        m_o.start = parse_date(m_start);
        if (m_o.days < 1 || m_o.days > 36600)
            throw UsageError(fmt::format("--days must be in 1..36600, not {}", m_o.days));
        m_o.levels_hpa = m_levels == "era5" ? synth::era5_levels_hpa() : synth::opendata_levels_hpa();
        m_o.steps_h = parse_integer_list(m_steps, "--steps-h", 1, 240, "a whole number of hours");
        if (!m_old_runs.empty())
            throw UsageError(
                "--runs is now --run-hours here (the base hours of the forecast runs, UTC); --runs counts "
                "Monte Carlo runs in montecarlo and demo");
        m_o.run_hours = parse_integer_list(m_runs, "--run-hours", 0, 23, "a whole number of hours");
        m_o.analysis_hours = parse_integer_list(m_an_hours, "--analysis-hours", 0, 23, "a whole number of hours");
        m_o.layout = m_layout == "mixed"       ? synth::Layout::mixed
                     : m_layout == "per-param" ? synth::Layout::per_param
                                               : synth::Layout::per_base;
        if (m_o.site_lon_deg > 180.0) m_o.site_lon_deg -= 360.0;
        auto& g = m_o.grid;
        if (m_grid == "reduced_gg") {
            g.kind = ingest::GridDefinition::Kind::reduced_gg;
            if (!m_area.empty())
                throw UsageError("--bbox-deg applies to --grid regular_ll only (reduced_gg is global)");
        } else if (m_area.empty()) {
            const double s = g.step_deg;
            g.north_deg = std::ceil((m_o.site_lat_deg + 2.5) / s) * s;
            g.south_deg = std::floor((m_o.site_lat_deg - 2.5) / s) * s;
            g.west_deg = std::floor((m_o.site_lon_deg - 2.5) / s) * s;
            g.east_deg = std::ceil((m_o.site_lon_deg + 2.5) / s) * s;
            g.north_deg = std::min(g.north_deg, 90.0);
            g.south_deg = std::max(g.south_deg, -90.0);
        } else {
            double n = 0, w = 0, so = 0, e = 0;
            char c1 = 0, c2 = 0, c3 = 0;
            std::istringstream in(m_area);
            if (!(in >> n >> c1 >> w >> c2 >> so >> c3 >> e) || c1 != '/' || c2 != '/' || c3 != '/' || !in.eof())
                throw UsageError(fmt::format("--bbox-deg '{}' is not N/W/S/E in degrees", m_area));
            if (!(n > so) || !(e > w) || n > 90 || so < -90 || e - w > 360)
                throw UsageError(
                    fmt::format("--bbox-deg '{}' needs N > S, E > W, within -90..90 and 360 degrees", m_area));
            g.north_deg = n;
            g.west_deg = w;
            g.south_deg = so;
            g.east_deg = e;
            double lon = m_o.site_lon_deg;
            while (lon < w) lon += 360.0;
            while (lon > e) lon -= 360.0;
            if (m_o.site_lat_deg > n || m_o.site_lat_deg < so || lon < w)
                throw UsageError(fmt::format("the site {} N {} E is outside --bbox-deg {}", m_o.site_lat_deg,
                                             m_o.site_lon_deg, m_area));
        }
        if (m_truth_in.empty()) m_o.truth = synth::ErrorTruth::defaults(m_o.steps_h);
        if (m_independent && (m_tau_h || m_tau_base_h))
            throw UsageError("--independent-errors contradicts --tau-h/--tau-base-h; give one or the other");
    }

private:
    static UtcSeconds parse_date(const std::string& text) { return parse_time_flag(text, "--start"); }

    synth::SynthOptions m_o = default_options();
    std::string m_out;
    std::string m_start = "2007-01-01";
    std::string m_levels = "era5";
    std::string m_grid = "regular_ll";
    std::string m_area;
    std::string m_steps = "6,18,30,42,54,66";
    std::string m_runs = "0,12";
    std::string m_old_runs;
    std::string m_an_hours = "0,6,12,18";
    std::string m_layout = "per-base";
    std::string m_truth_in;
    std::optional<double> m_tau_h, m_tau_base_h;
    bool m_independent = false;
    ProgressFlags m_progress;
};

}  // namespace

std::unique_ptr<Command> make_synth_command() { return std::make_unique<SynthCommand>(); }

}  // namespace bdisp::tools
