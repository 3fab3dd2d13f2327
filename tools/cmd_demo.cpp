// bdisp demo: the whole pipeline on shipped inputs, by running the commands themselves
// (synth -> ingest -> stats -> predict -> disperse -> montecarlo -> report) into a fresh folder.

#include "tools/cmd_demo.hpp"
#include "tools/options.hpp"
#include "tools/progress.hpp"

#include "core/error.hpp"
#include "core/files.hpp"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>

namespace bdisp::tools {

namespace {

namespace fs = std::filesystem;

class DemoCommand final : public Command {
public:
    DemoCommand() : Command("demo", "the whole pipeline on the shipped samples, into a fresh folder") {
        m_app.description(
            "Writes a synthetic IFS-like archive for Arbatax (winter 2007, lead times 6 and 18 h), ingests it\n"
            "into a catalog, fits the error models, predicts the ascent of the sample balloon\n"
            "(samples/balloon-dtft1.json) on the 18 h forecast for 2007-02-24, propagates the errors onto it by "
            "LinCov\n"
            "and checks the ellipse by Monte Carlo. Prints sigma and the ellipse at 29.5 km (just below where the "
            "envelope reaches its design volume and vents into float), the\n"
            "coverage of both ellipses, and where the files are; report.html shows it all on a map.");
        m_app.add_option("--out", m_out, "output folder (must not exist, or be empty)")->capture_default_str();
        m_app.add_option("--samples", m_samples,
                         "folder with balloon-dtft1.json; default: samples/ of the source tree bdisp was built from");
        // From 2007-01-26 the archive reaches the launch day, 2007-02-24, on its 30th day: fewer days
        // would fail at predict (the run flown, 2007-02-23 12 UTC, is not in the files).
        m_app
            .add_option("--days", m_days, "days of archive (more: tighter statistics, slower; 30 reach the launch day)")
            ->check(number_range(30, 3650))
            ->capture_default_str();
        m_app.add_option("--runs", m_runs, "Monte Carlo runs")->check(number_range(10, 100000))->capture_default_str();
        m_app.add_flag("--force", m_force, "use --out even if it holds files (they are overwritten)");
        m_progress.add_options(m_app);
    }

    int run() override {
        const fs::path out(m_out);
        check_output_folder(out);
        if (fs::exists(out) && !fs::is_empty(out) && !m_force)
            throw DataError(
                fmt::format("{} is not empty; the demo writes into a fresh folder (or use --force)", m_out));
        create_output_folder(out);
        const std::string balloon = (fs::path(m_samples) / "balloon-dtft1.json").string();
        if (!fs::exists(balloon)) throw DataError(fmt::format("the sample balloon {} is missing (--samples)", balloon));
        const std::string archive = (out / "archive").string(), db = (out / "catalog.sqlite").string();
        const std::string force = m_force ? "--force" : "";
        // Each step shows its own progress line; the demo passes its --progress/--no-progress on.
        const std::string progress = m_progress.forwarded();
        const auto t0 = std::chrono::steady_clock::now();

        // 0.5 degrees over 36..44 N, 3..17 E: the forecast area predict decodes around the site
        // (3 degrees of latitude each side) with room for a winter drift to the east.
        step("synth", {"--out", archive, "--start", "2007-01-26", "--days", std::to_string(m_days), "--steps-h", "6,18",
                       "--bbox-deg", "44/3/36/17", "--grid-step-deg", "0.5", "--seed", "2007", force, progress});
        step("ingest", {"--db", db, "--site", "arbatax", "--lat-deg", "39.93", "--lon-deg", "9.70", progress, archive});
        step("stats", {"--db", db, "--site", "arbatax", "--leads-h", "6,18", progress});
        // The ascent on the 18 h forecast of the 2007-02-23 12 UTC run, launch 06 UTC on the 24th.
        const std::string traj = (out / "trajectory.csv").string();
        step("predict", {"--balloon", balloon, "--launch", "2007-02-24T06:00Z", "--forecast", archive + "/fc", "--base",
                         "2007-02-23T12:00Z", "--sensitivity", "numeric", "--out", traj, "--force", progress});
        // disperse and montecarlo fly the same launch on the same run with the same models.
        const auto launch_on_run = [&](std::vector<std::string> extra) {
            std::vector<std::string> args{"--db",       db,
                                          "--site",     "arbatax",
                                          "--lead-h",   "18",
                                          "--balloon",  balloon,
                                          "--launch",   "2007-02-24T06:00Z",
                                          "--forecast", archive + "/fc",
                                          "--base",     "2007-02-23T12:00Z",
                                          "--force",    progress};
            args.insert(args.end(), extra.begin(), extra.end());
            return args;
        };
        const std::string disp = (out / "disperse").string();
        step("disperse", launch_on_run({"--altitudes-m", "10000,20000,29500", "--out", disp}));
        const std::string mc = (out / "montecarlo").string();
        step("montecarlo",
             launch_on_run({"--runs", std::to_string(m_runs), "--seed", "1", "--altitudes-m", "29500", "--out", mc}));
        const std::string report = (out / "report.html").string();
        step("report", {"--disperse", disp, "--montecarlo", mc, "--trajectory", traj, "--title",
                        "bdisp demo: Arbatax, launch 2007-02-24 06 UTC, lead 18 h", "--out", report, "--force"});
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

        // The short table.
        const auto summary = read_json(fs::path(disp) / "summary.json");
        const auto coverage = read_json(fs::path(mc) / "coverage.json");
        fmt::print("\nbdisp demo: Arbatax, launch 2007-02-24 06 UTC, lead 18 h, P = {:.4g} ({:.0f} s)\n",
                   summary["probability"].get<double>(), seconds);
        fmt::print("{:>9} {:>11} {:>11} {:>7} {:>26}\n", "altitude", "sigma_E", "sigma_N", "corr",
                   "covariance ellipse");
        for (const auto& r : summary["rows"])
            fmt::print("{:>7.0f} m {:>9.0f} m {:>9.0f} m {:>+7.2f} {:>9.0f} x {:>6.0f} m at {:>3.0f} deg\n",
                       r["altitude_m"].get<double>(), r["sigma_east_m"].get<double>(), r["sigma_north_m"].get<double>(),
                       r["correlation"].get<double>(), r["ellipse"]["semi_major_m"].get<double>(),
                       r["ellipse"]["semi_minor_m"].get<double>(), r["ellipse"]["azimuth_deg"].get<double>());
        for (const auto& r : coverage["rows"])
            fmt::print(
                "Monte Carlo at {:.0f} m ({} runs): {:.1f}% inside the covariance ellipse, {:.1f}% inside the "
                "paper's, {:.1f}% inside the wind-only one; sample/analytic sigma E {:.3f}, N {:.3f}\n",
                r["altitude_m"].get<double>(), r["n_runs"].get<int>(), 100 * r["inside_frac"].get<double>(),
                100 * r["inside_frac_paper"].get<double>(), 100 * r["inside_frac_wind_only"].get<double>(),
                r["sigma_ratio_east"].get<double>(), r["sigma_ratio_north"].get<double>());
        fmt::print(
            "files: {}/ (report.html, archive/, catalog.sqlite, trajectory.csv, disperse/: sigma.csv summary.json "
            "dispersion.geojson dispersion.kml sigma.png dispersion.png; montecarlo/: points.csv "
            "coverage.json montecarlo.png)\n",
            m_out);
        return 0;
    }

private:
    void step(const std::string& name, std::vector<std::string> args) {
        args.erase(std::remove(args.begin(), args.end(), std::string()), args.end());
        ++m_step;
        fmt::print(stderr, "\n== bdisp {} (step {} of {})\n", name, m_step, n_steps);
        std::fflush(stdout);
        for (auto& c : make_commands()) {
            if (c->name() != name) continue;
            if (!c->setup(args)) throw Error(fmt::format("bdisp {} printed its help instead of running", name));
            const int rc = c->run();
            std::fflush(stdout);
            if (rc != 0) throw DataError(fmt::format("bdisp {} left something out (exit {}); see above", name, rc));
            return;
        }
        throw Error(fmt::format("no command {}", name));
    }

    static nlohmann::json read_json(const fs::path& p) {
        std::ifstream in(p);
        if (!in) throw DataError(fmt::format("{} is missing", p.string()));
        return nlohmann::json::parse(in);
    }

    std::string m_out = "demo-out", m_samples = BDISP_SAMPLES_DIR;
    int m_days = 60, m_runs = 1000;
    bool m_force = false;
    ProgressFlags m_progress;
    static constexpr int n_steps = 7;  ///< synth, ingest, stats, predict, disperse, montecarlo, report
    int m_step = 0;
};

}  // namespace

std::unique_ptr<Command> make_demo_command() { return std::make_unique<DemoCommand>(); }

}  // namespace bdisp::tools
