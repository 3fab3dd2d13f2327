// bdisp report: the outputs of disperse (and montecarlo, verify, a target area) as one self-contained HTML page.

#include "tools/cmd_report.hpp"

#include "core/error.hpp"
#include "model/target_area.hpp"
#include "report/coastline.hpp"
#include "report/html_report.hpp"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace bdisp::tools {

namespace {

namespace fs = std::filesystem;

std::string read_file(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    if (!in) throw DataError(fmt::format("cannot open {}", p.string()));
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

nlohmann::json read_json(const fs::path& p) {
    try {
        return nlohmann::json::parse(read_file(p));
    } catch (const nlohmann::json::exception& e) {
        throw DataError(fmt::format("{} is not JSON: {}", p.string(), e.what()));
    }
}

class ReportCommand final : public Command {
public:
    ReportCommand()
        : Command("report",
                  "one self-contained HTML page: map, ellipses, sigma(h), models, Monte Carlo, verification") {
        m_app.description(
            "Reads the folder bdisp disperse wrote (summary.json, sigma.csv, its PNGs) and the trajectory, and\n"
            "optionally the folder of bdisp montecarlo (coverage.json, points.csv, montecarlo.png), the folder of\n"
            "bdisp verify (verify.json, reliability.png, pit.png) and a target area (GeoJSON), and writes one\n"
            "HTML file that opens offline: a Leaflet map (inlined) with GSHHG coastlines, OpenStreetMap tiles when\n"
            "online, the track, the launch, the predicted point at the highest asked altitude, the ellipses at the\n"
            "asked altitudes and the target area; the sigma(h) chart; the error models with their 95% intervals;\n"
            "the Monte Carlo coverage and P(target); the verification's coverage, mean d2/2 and figures.\n"
            "See docs/dispersion.md.");
        m_app.add_option("--disperse", m_disperse, "folder written by bdisp disperse")->required();
        m_app.add_option("--montecarlo", m_montecarlo, "folder written by bdisp montecarlo (optional)");
        m_app.add_option("--verify", m_verify, "folder written by bdisp verify (optional)");
        m_app.add_option("--target", m_target,
                         "target area drawn on the map (GeoJSON Polygon or MultiPolygon, as montecarlo and window "
                         "take it); default: the one montecarlo's coverage.json names, when that file is there");
        m_app.add_option("--trajectory", m_trajectory,
                         "trajectory CSV (default: the one named in the disperse summary.json)");
        m_app.add_option("--title", m_title, "page title (default: from the summary)");
        m_app
            .add_option("--coastlines", m_coastlines,
                        "GSHHG resolution of the offline coastlines: auto (by the map's size), c (25 km), l (5 km), i "
                        "(1 km), or none")
            ->check(CLI::IsMember({"auto", "c", "l", "i", "none"}))
            ->capture_default_str();
        m_app.add_option("--out", m_out, "the HTML file to write (.html)")->required();
        m_app.add_flag("--force", m_force, "overwrite --out");
    }

    int run() override {
        const fs::path disp(m_disperse);
        report::ReportInput in;
        in.summary = read_json(disp / "summary.json");
        std::string traj = m_trajectory;
        if (traj.empty()) {
            if (!in.summary.contains("trajectory") || !in.summary["trajectory"].is_string())
                throw DataError(
                    fmt::format("{} names no trajectory; give --trajectory", (disp / "summary.json").string()));
            traj = in.summary["trajectory"].get<std::string>();
            if (!fs::exists(traj))
                throw DataError(fmt::format("the trajectory {} named in {} is not there; give --trajectory", traj,
                                            (disp / "summary.json").string()));
        }
        in.trajectory = model::read_trajectory_csv(traj);
        in.sigma = report::read_sigma_csv(disp / "sigma.csv");
        for (const auto& [file, caption] :
             {std::pair{"dispersion.png", "Dispersion map (gnuplot)"}, {"sigma.png", "σ(h) by error source"}})
            if (fs::exists(disp / file)) in.images.push_back({caption, read_file(disp / file)});
        if (!m_montecarlo.empty()) {
            const fs::path mc(m_montecarlo);
            in.coverage = read_json(mc / "coverage.json");
            if (fs::exists(mc / "points.csv")) in.mc_points = report::read_points_csv(mc / "points.csv");
            if (fs::exists(mc / "montecarlo.png"))
                in.images.push_back({"Monte Carlo positions and ellipses", read_file(mc / "montecarlo.png")});
        }
        if (!m_verify.empty()) {
            const fs::path v(m_verify);
            in.verification = read_json(v / "verify.json");
            if (!in.verification->contains("altitudes") || !(*in.verification)["altitudes"].is_array())
                throw DataError(
                    fmt::format("{} has no altitudes: is it bdisp verify's output?", (v / "verify.json").string()));
            for (const auto& [file, caption] :
                 {std::pair{"reliability.png", "Reliability of the ellipses (observed coverage against P)"},
                  {"pit.png", "PIT histograms of the covariance ellipse"}})
                if (fs::exists(v / file)) in.verification_images.push_back({caption, read_file(v / file)});
        }
        std::string target = m_target;
        if (target.empty() && in.coverage && in.coverage->contains("target") && (*in.coverage)["target"].is_string() &&
            fs::exists((*in.coverage)["target"].get<std::string>()))
            target = (*in.coverage)["target"].get<std::string>();
        if (!target.empty()) {
            try {
                in.target = model::read_target_area(target);
            } catch (const DataError& e) {
                throw DataError(fmt::format("--target: {}", e.what()));
            }
            if (in.coverage && in.coverage->contains("target") && (*in.coverage)["target"].is_string() &&
                fs::path((*in.coverage)["target"].get<std::string>()).lexically_normal() !=
                    fs::path(target).lexically_normal())
                say("the map draws --target {}; the P(target) of {} is that of {}", target,
                    (fs::path(m_montecarlo) / "coverage.json").string(), (*in.coverage)["target"].get<std::string>());
        }
        in.title = !m_title.empty()
                       ? m_title
                       : fmt::format("bdisp dispersion report: {}lead {:g} h, P = {:.4g}",
                                     in.summary.contains("launch_utc") && in.summary["launch_utc"].is_string()
                                         ? "launch " + in.summary["launch_utc"].get<std::string>() + ", "
                                         : std::string(),
                                     in.summary.value("lead_h", 0.0), in.summary.value("probability", 0.0));
        if (m_coastlines == "none") {
            in.coastline_note = "none (--coastlines none)";
        } else {
            const auto box = report::report_box(in);
            try {
                const char res = m_coastlines == "auto" ? report::coastline_resolution_for(box) : m_coastlines[0];
                in.coastlines = report::coastlines(box, res);
                in.coastline_note = fmt::format("GSHHG 2.3 ({} resolution) from {}, {} pieces", res,
                                                report::gshhg_dir().string(), in.coastlines.size());
            } catch (const DataError& e) {
                say("no offline coastlines: {}", e.what());
                in.coastline_note = "none (" + std::string(e.what()) + ")";
            }
        }
        const std::string html = report::html_report(in);
        const fs::path out(m_out);
        if (fs::exists(out) && !m_force) throw DataError(fmt::format("{} exists; use --force to overwrite", m_out));
        if (out.has_parent_path()) fs::create_directories(out.parent_path());
        // Written beside and renamed: a reader never sees half a page.
        const fs::path tmp = out.string() + ".tmp";
        {
            std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
            if (!f || !(f << html) || !f.flush()) throw DataError(fmt::format("cannot write {}", tmp.string()));
        }
        fs::rename(tmp, out);
        fmt::print("bdisp report: {} ({:.0f} kB, {} ellipses, {} coastline pieces{}{}{})\n", m_out,
                   html.size() / 1024.0, in.summary.contains("rows") ? in.summary["rows"].size() : 0,
                   in.coastlines.size(), in.coverage ? ", Monte Carlo" : "", in.target ? ", target area" : "",
                   in.verification ? ", verification" : "");
        return 0;
    }

protected:
    void validate() override {
        const std::string ext = fs::path(m_out).extension().string();
        if (ext != ".html" && ext != ".htm")
            throw UsageError(fmt::format("--out {}: the report is HTML; name it .html", m_out));
    }

private:
    std::string m_disperse, m_montecarlo, m_verify, m_target, m_trajectory, m_title, m_coastlines = "auto", m_out;
    bool m_force = false;
};

}  // namespace

std::unique_ptr<Command> make_report_command() { return std::make_unique<ReportCommand>(); }

}  // namespace bdisp::tools
