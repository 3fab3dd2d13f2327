// bdisp plot acf: the paper's Figs. 3-4 from the catalog: for u, v, T and p, the empirical
// autocorrelation R(dz) of the forecast error (points) and the fitted R0 exp(-|dz|/Z) (line), in
// four panels, drawn by gnuplot (report/gnuplot.hpp). Later plots (sensitivity, ...) join as
// further values of the positional argument.

#include "tools/cmd_plot.hpp"

#include "model/ascent_simulator.hpp"
#include "model/sensitivity.hpp"
#include "tools/atmosphere_source.hpp"
#include "tools/options.hpp"

#include "core/error.hpp"
#include "db/catalog.hpp"
#include "db/error_models.hpp"
#include "report/gnuplot.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>

namespace bdisp::tools {
namespace {

struct VariableLabel {
    const char* name;
    const char* unit2;  // R's unit in gnuplot enhanced text
};

VariableLabel label_of(const std::string& v) {
    if (v == "u") return {"u (eastward wind)", "m^2/s^2"};
    if (v == "v") return {"v (northward wind)", "m^2/s^2"};
    if (v == "t") return {"T (temperature)", "K^2"};
    return {"p (pressure at fixed altitude)", "Pa^2"};
}

std::string interval(const std::optional<double>& lo, const std::optional<double>& hi, const char* spec) {
    if (!lo || !hi) return "";
    return fmt::format(fmt::runtime(std::string(" [") + spec + ", " + spec + "]"), *lo, *hi);
}

class PlotCommand final : public Command {
public:
    PlotCommand()
        : Command("plot",
                  "draw figures: acf (the paper's Figs. 3-4, from the catalog), sensitivity (along an ascent)") {
        m_app
            .add_option("what", m_what,
                        "acf: empirical and fitted autocorrelation of u, v, T, p at one lead (--db --site --lead-h); "
                        "sensitivity: analytic (Eqs. 11-18) and numeric dVz/dp, dVz/dT, dVz/dM along the ascent of "
                        "--balloon at --launch")
            ->required()
            ->check(CLI::IsMember({"acf", "sensitivity"}));
        m_app.add_option("--db", m_db, "catalog file (SQLite), for acf");
        m_app.add_option("--site", m_site, "launch site name, for acf");
        m_app
            .add_option("--lead-h,--lead", m_lead_h, "lead time, hours (0..10000), for acf (no default: acf needs it)")
            ->check(number_range(0.0, max_lead_h));
        m_app.add_option("--balloon", m_balloon, "balloon description (JSON), for sensitivity");
        m_app.add_option("--launch", m_launch, "launch time, ISO 8601 UTC, for sensitivity");
        m_app
            .add_option("--numeric-layer-m", m_layer_m, "depth of the perturbed layer of the numeric sensitivities, m")
            ->check(number_range(50.0, 20000.0))
            ->capture_default_str();
        m_atmosphere.add_options(m_app);
        m_app.add_option("--out", m_out, "image file, .png or .svg")->required();
        m_app.add_flag("--force", m_force, "replace --out if it exists");
        m_app.add_option("--estimator", m_estimator, "levels or grid")
            ->check(CLI::IsMember({"levels", "grid"}))
            ->capture_default_str();
        m_app.add_option("--options", m_option_key,
                         "option set (bdisp query's option_key); default: that of the newest run with models");
    }

protected:
    void validate() override {
        const std::string ext = std::filesystem::path(m_out).extension().string();
        if (ext != ".png" && ext != ".svg") throw UsageError("--out " + m_out + " must end in .png or .svg");
        if (m_what == "acf" && (m_db.empty() || m_site.empty() || m_lead_h < 0.0))
            throw UsageError("plot acf needs --db, --site and --lead-h");
        if (m_what == "sensitivity") {
            if (m_balloon.empty() || m_launch.empty())
                throw UsageError("plot sensitivity needs --balloon and --launch");
            m_launch_s = parse_time_flag(m_launch, "--launch");
            m_atmosphere.validate();
        }
    }

    // Analytic (Eqs. 11-14 below the WMO tropopause, 16-18 above) and numeric sensitivities along
    // the ascent, three panels against altitude.
    int run_sensitivity() {
        const model::Balloon balloon = model::load_balloon(m_balloon);
        const auto atmosphere = m_atmosphere.build(balloon, m_launch_s, "plot sensitivity");
        const model::AscentSimulator sim(balloon, model::SimulationOptions{});
        const double launch = static_cast<double>(m_launch_s);
        const model::Trajectory t = sim.run(*atmosphere, launch);
        const double tropopause = model::wmo_tropopause_m(*atmosphere, balloon.launch_lat_deg, balloon.launch_lon_deg,
                                                          launch, balloon.launch_altitude_m, 40000.0);
        const auto analytic =
            model::analytic_sensitivities(balloon, t.points, std::isnan(tropopause) ? INFINITY : tropopause);
        model::NumericSteps steps;
        steps.layer_m = m_layer_m;
        const auto numeric = model::numeric_sensitivities(sim, *atmosphere, launch, t.points, steps);
        const char* titles[3] = {"-dVz/dp_{air} (log scale)", "dVz/dT_{air}", "dVz/dM_{gas}"};
        const char* units[3] = {"(m/s)/Pa", "(m/s)/K", "(m/s)/kg"};
        std::vector<report::Figure> figures;
        for (int k = 0; k < 3; ++k) {
            report::Figure f;
            f.title = titles[k];
            f.x_label = units[k];
            f.y_label = "altitude (km)";
            f.extra_commands = {"set key bottom right"};
            // Powers of ten on the log axis (pngcairo and svg render the enhanced-text exponent).
            if (k == 0) {
                f.extra_commands.push_back("set logscale x");
                f.extra_commands.push_back("set format x '10^{%L}'");
            }
            if (!std::isnan(tropopause))
                f.extra_commands.push_back(
                    fmt::format("set arrow from graph 0, first {0:.3f} to graph 1, first {0:.3f} "
                                "nohead dt 3 lc rgb '#888888'",
                                tropopause / 1000.0));
            report::Series a{"analytic (Eqs. 11-18)", {}, {}, "lines", "lw 2 lc rgb '#d62728'"};
            report::Series n{fmt::format("numeric (simulator, {:.0f} m layer)", m_layer_m),
                             {},
                             {},
                             "lines",
                             "lw 2 lc rgb '#1f77b4'"};
            // The ascent until the envelope is full: beyond, the balloon decelerates into float.
            for (std::size_t i = 0; i < t.points.size() && t.points[i].volume_m3 < 0.999 * balloon.design_volume_m3;
                 ++i) {
                const double va[3] = {-analytic[i].dvz_dp, analytic[i].dvz_dt, analytic[i].dvz_dm};
                const double vn[3] = {-numeric[i].dvz_dp, numeric[i].dvz_dt, numeric[i].dvz_dm};
                const double z = t.points[i].altitude_m / 1000.0;
                if (std::isfinite(va[k]) && (k != 0 || va[k] > 0)) a.x.push_back(va[k]), a.y.push_back(z);
                if (std::isfinite(vn[k]) && (k != 0 || vn[k] > 0)) n.x.push_back(vn[k]), n.y.push_back(z);
            }
            f.series.push_back(a);
            f.series.push_back(n);
            figures.push_back(f);
        }
        report::draw(figures,
                     report::Layout{1, 3,
                                    fmt::format("sensitivities of the ascent rate, {} (WMO tropopause {:.0f} m)",
                                                balloon.name.empty() ? m_balloon : balloon.name, tropopause),
                                    1500, 600},
                     m_out);
        fmt::print(stderr, "bdisp plot sensitivity: wrote {} ({} points, float {:.0f} m)\n", m_out, t.points.size(),
                   t.points.back().altitude_m);
        return 0;
    }

public:
    int run() override {
        report::check_figure_path(m_out);
        if (std::filesystem::exists(m_out) && !m_force)
            throw DataError(fmt::format("the output file '{}' exists; use --force to replace it", m_out));
        if (m_what == "sensitivity") return run_sensitivity();
        db::Catalog catalog(m_db, db::OpenMode::read_only);
        const auto models =
            db::current_error_models(catalog, m_site, m_lead_h, m_estimator,
                                     m_option_key.empty() ? std::nullopt : std::optional<std::string>(m_option_key));
        std::vector<report::Figure> figures;
        for (const auto& m : models) {
            const VariableLabel l = label_of(m.variable);
            report::Figure f;
            f.title = fmt::format("{}, lead {:g} h", l.name, m.lead_h);
            f.x_label = "altitude difference {/Symbol D}z (km)";
            f.y_label = fmt::format("R({{/Symbol D}}z) ({})", l.unit2);
            report::Series emp;
            emp.title = fmt::format("empirical ({} pairs)", m.n_pairs);
            emp.style = "points";
            emp.extra = "pt 7 ps 0.6 lc rgb '#1f77b4'";
            double max_lag = 0.0;
            for (const auto& p : m.acf) {
                max_lag = std::max(max_lag, p.lag_m);
                if (!p.r) continue;
                emp.x.push_back(p.lag_m / 1000.0);
                emp.y.push_back(*p.r);
            }
            report::Series fit;
            fit.title = fmt::format("R_0 e^{{-|{{/Symbol D}}z|/Z}}: R_0 = {:.4g}{} {}, Z = {:.0f}{} m", m.r0,
                                    interval(m.r0_ci_lo, m.r0_ci_hi, "{:.4g}"), l.unit2, m.z_m,
                                    interval(m.z_ci_lo_m, m.z_ci_hi_m, "{:.0f}"));
            fit.style = "lines";
            fit.extra = "lw 2 lc rgb '#d62728'";
            constexpr int n = 200;
            for (int i = 0; i <= n; ++i) {
                const double lag = max_lag * i / n;
                fit.x.push_back(lag / 1000.0);
                fit.y.push_back(m.r0 * std::exp(-lag / m.z_m));
            }
            f.series = {emp, fit};
            f.extra_commands = {"set key top right", "set grid", "set xzeroaxis"};
            figures.push_back(std::move(f));
        }
        report::Layout layout;
        layout.rows = 2;
        layout.columns = 2;
        layout.width_px = 1400;
        layout.height_px = 1000;
        const auto& first = models.front();
        layout.title = fmt::format(
            "{}: forecast-error autocorrelation, lead {:g} h, {} estimator, {} .. {} (mean by "
            "altitude removed)",
            m_site, m_lead_h, m_estimator, format_iso8601(first.from).substr(0, 10),
            format_iso8601(first.to).substr(0, 10));
        report::draw(figures, layout, m_out);
        fmt::print(stderr, "bdisp plot acf: wrote {} ({} panels, run {}, options {})\n", m_out, figures.size(),
                   first.run_id, first.option_key);
        if (models.size() < 4) {
            std::string missing;
            for (const char* v : {"u", "v", "t", "p"})
                if (std::none_of(models.begin(), models.end(), [&](const auto& m) { return m.variable == v; }))
                    missing += (missing.empty() ? "" : ", ") + std::string(v);
            fmt::print(stderr,
                       "bdisp plot acf: no current model of {} at lead {:g} h (its fit was left out): not drawn\n",
                       missing, m_lead_h);
            return 1;
        }
        return 0;
    }

private:
    std::string m_what, m_db, m_site, m_out, m_option_key, m_balloon, m_launch;
    double m_lead_h = -1.0, m_layer_m = 600.0;
    bool m_force = false;
    UtcSeconds m_launch_s = 0;
    AtmosphereSource m_atmosphere;
    std::string m_estimator = "levels";
};

}  // namespace

std::unique_ptr<Command> make_plot_command() { return std::make_unique<PlotCommand>(); }

}  // namespace bdisp::tools
