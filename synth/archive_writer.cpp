#include "synth/archive_writer.hpp"

#include "core/constants.hpp"
#include "core/error.hpp"
#include "core/exponential_process.hpp"
#include "core/files.hpp"
#include "core/random.hpp"
#include "synth/correlated_errors.hpp"
#include "synth/synthetic_weather.hpp"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <thread>

namespace bdisp::synth {

namespace fs = std::filesystem;

std::vector<long> era5_levels_hpa() {
    return {1,   2,   3,   5,   7,   10,  20,  30,  50,  70,  100, 125, 150, 175, 200, 225, 250, 300, 350,
            400, 450, 500, 550, 600, 650, 700, 750, 775, 800, 825, 850, 875, 900, 925, 950, 975, 1000};
}

std::vector<long> opendata_levels_hpa() { return {50, 100, 150, 200, 250, 300, 400, 500, 600, 700, 850, 925, 1000}; }

namespace {

constexpr long param_z = 129, param_t = 130, param_u = 131, param_v = 132, param_gh = 156;

struct Field {
    std::string type;  // an | fc
    UtcSeconds base = 0;
    long step_h = 0;
    long param_id = 0;  // 0: every parameter
};

struct FileJob {
    fs::path path;
    std::vector<Field> fields;
};

// Level values of one field at the site.
struct SiteLevels {
    std::vector<double> h_m;  // geopotential height, gpm
    std::vector<double> t_k, u_m_s, v_m_s;
    std::vector<double> dudlnp, dvdlnp;  // shear in ln p, for the thermal-wind structure
};

// One row of errors.csv.
struct ErrorRow {
    UtcSeconds base;
    long step_h, level_hpa;
    double z_an_m, z_fc_m, du, dv, dt, dp;
};

class Generator {
public:
    explicit Generator(const SynthOptions& o)
        : m_o(o), m_weather(o.seed, o.start, o.start + (o.days + 4) * seconds_per_day) {
        // Levels from the top of the atmosphere down, so altitudes increase with the index reversed.
        m_levels = o.levels_hpa;
        std::sort(m_levels.begin(), m_levels.end());
        // Horizontal structure: east/north distances from the site, bounded far away (global grids).
        ingest::GribWriter probe(o.edition, o.grid, o.bits_per_value);
        const auto& lats = probe.latitudes_deg();
        const auto& lons = probe.longitudes_deg();
        constexpr double radius_m = 6371000.0, bound_m = 2.0e6;
        const double coslat = std::cos(o.site_lat_deg * constants::deg_to_rad);
        m_x_m.resize(lats.size());
        m_y_m.resize(lats.size());
        for (std::size_t i = 0; i < lats.size(); ++i) {
            double dlon = std::fmod(lons[i] - o.site_lon_deg + 540.0, 360.0) - 180.0;
            const double x = radius_m * coslat * dlon * constants::deg_to_rad;
            const double y = radius_m * (lats[i] - o.site_lat_deg) * constants::deg_to_rad;
            m_x_m[i] = bound_m * std::tanh(x / bound_m);
            m_y_m[i] = bound_m * std::tanh(y / bound_m);
        }
        m_f0 = 2.0 * constants::earth_omega_rad_s * std::sin(o.site_lat_deg * constants::deg_to_rad);
    }

    // Analysis at the site for the valid time: heights of the levels and T, u, v there.
    SiteLevels analysis(UtcSeconds valid) const {
        const Column c(m_o.site_lat_deg, valid, m_weather.at(valid));
        SiteLevels s;
        for (long p_hpa : m_levels) {
            const double h = c.geopotential_height_of_pressure_m(100.0 * static_cast<double>(p_hpa));
            s.h_m.push_back(h);
            fill_at(c, h, s);
        }
        return s;
    }

    // The drawn errors of one forecast, bottom (highest pressure) level first.
    struct ForecastErrors {
        std::vector<double> z_an, h_fc, z_fc, dp;
        std::vector<double> err[3];  // u, v, t at z_fc
    };
    // draw(variable index u v t p = 0..3, altitudes, R0, Z): the exponential process there.
    using Draw = std::function<std::vector<double>(int, std::span<const double>, double, double)>;

    // Errors of base b at step L (docs/synth.md).
    ForecastErrors errors(UtcSeconds base, long step_h, const Draw& draw) const {
        const UtcSeconds valid = base + step_h * seconds_per_hour;
        const Column c(m_o.site_lat_deg, valid, m_weather.at(valid));
        const std::size_t n = m_levels.size();
        ForecastErrors e;
        // Analysis level heights, bottom (highest pressure) first so altitude increases.
        e.z_an.resize(n);
        for (std::size_t k = 0; k < n; ++k)
            e.z_an[k] = geometric_from_geopotential_height_m(
                c.geopotential_height_of_pressure_m(100.0 * static_cast<double>(m_levels[n - 1 - k])));
        const double lead = static_cast<double>(step_h);
        const auto& mp = m_o.truth.find(lead, "p");
        e.dp = draw(3, e.z_an, mp.r0, mp.z_m);
        // The forecast's level k sits where the analysis pressure is p_k - dp_k, so that
        // p_fc(z) - p_an(z) = dp there (the error frozen over the shift of metres to hundreds of metres).
        e.h_fc.resize(n);
        e.z_fc.resize(n);
        for (std::size_t k = 0; k < n; ++k) {
            const double p_k = 100.0 * static_cast<double>(m_levels[n - 1 - k]);
            if (e.z_an[k] > p_error_taper_altitude_m)
                e.dp[k] *= p_k / c.pressure_pa(geopotential_height_from_geometric_m(p_error_taper_altitude_m));
            e.h_fc[k] = c.geopotential_height_of_pressure_m(p_k - e.dp[k]);
            e.z_fc[k] = geometric_from_geopotential_height_m(e.h_fc[k]);
            if (k > 0 && !(e.z_fc[k] > e.z_fc[k - 1]))
                throw DataError(
                    fmt::format("the pressure error at {} hPa reorders the forecast levels; lower r0 of p "
                                "for lead {} h",
                                m_levels[n - 1 - k], step_h));
        }
        // u, v, T errors at the forecast levels' own altitudes.
        const char* names[3] = {"u", "v", "t"};
        for (int var = 0; var < 3; ++var) {
            const auto& m = m_o.truth.find(lead, names[var]);
            e.err[var] = draw(var, e.z_fc, m.r0, m.z_m);
        }
        return e;
    }

    // Independent errors: every (base, step, variable) from its own stream.
    ForecastErrors independent_errors(UtcSeconds base, long step_h) const {
        return errors(base, step_h, [&](int var, std::span<const double> z, double r0, double z_m) {
            // Streams 0..2 are u v t, 3 is p, as before the errors were correlated in time (the same archives for the
            // same seed).
            Rng rng(derive_seed(m_o.seed, {base, step_h, var}));
            return sample_exponential_process(z, r0, z_m, rng);
        });
    }

    // Forecast of base b at step L: the analysis valid at b + L plus the errors.
    SiteLevels forecast(UtcSeconds base, long step_h, const ForecastErrors& e, std::vector<ErrorRow>* rows) const {
        const UtcSeconds valid = base + step_h * seconds_per_hour;
        const Column c(m_o.site_lat_deg, valid, m_weather.at(valid));
        const std::size_t n = m_levels.size();
        SiteLevels s;
        // Back to the writer's order (increasing hPa: top first).
        for (std::size_t kk = 0; kk < n; ++kk) {
            const std::size_t k = n - 1 - kk;
            s.h_m.push_back(e.h_fc[k]);
            fill_at(c, e.h_fc[k], s);
            s.u_m_s.back() += e.err[0][k];
            s.v_m_s.back() += e.err[1][k];
            s.t_k.back() += e.err[2][k];
            if (rows)
                rows->push_back(
                    {base, step_h, m_levels[kk], e.z_an[k], e.z_fc[k], e.err[0][k], e.err[1][k], e.err[2][k], e.dp[k]});
        }
        return s;
    }

    // The errors of every forecast correlated in time (docs/synth.md), drawn run after run.
    std::map<std::pair<UtcSeconds, long>, ForecastErrors> correlated_errors(
        const std::vector<UtcSeconds>& bases) const {
        const FineGrid grid;
        const std::size_t per_var = drivers_per_variable(grid, m_levels.size());
        SeparableTimeDrivers drivers(4 * per_var, m_o.steps_h, valid_time_lattice_h(m_o.steps_h, m_o.run_hours),
                                     m_o.truth.time, derive_seed(m_o.seed, {0x65727273 /* "errs" */}));
        std::map<std::pair<UtcSeconds, long>, ForecastErrors> out;
        for (UtcSeconds b : bases) {
            drivers.next_run(b);
            for (long step : m_o.steps_h) {
                const auto d = drivers.at_step(step);
                out[{b, step}] = errors(b, step, [&](int var, std::span<const double> z, double r0, double z_m) {
                    return exponential_process_from_drivers(
                        z, r0, z_m, grid, d.subspan(static_cast<std::size_t>(var) * per_var, per_var));
                });
            }
        }
        return out;
    }

    // Grid values of one parameter at level index k (writer order) from the site levels:
    // geostrophic Phi(x, y) = Phi0 + f0 (v x - u y) and, by the hypsometric equation,
    // T(x, y) = T0 - (f0 / R)(x dv/dlnp - y du/dlnp); u and v uniform.
    void grid_values(const SiteLevels& s, std::size_t k, long param_id, std::vector<double>& out) const {
        const std::size_t n = m_x_m.size();
        out.resize(n);
        const double u = s.u_m_s[k], v = s.v_m_s[k];
        switch (param_id) {
            case param_u:
                std::fill(out.begin(), out.end(), u);
                break;
            case param_v:
                std::fill(out.begin(), out.end(), v);
                break;
            case param_t: {
                const double a = m_f0 / constants::r_air_j_kg_k;
                for (std::size_t i = 0; i < n; ++i)
                    out[i] = s.t_k[k] - a * (m_x_m[i] * s.dvdlnp[k] - m_y_m[i] * s.dudlnp[k]);
                break;
            }
            case param_z:
            case param_gh: {
                const double scale = param_id == param_z ? 1.0 : 1.0 / constants::g0_m_s2;
                const double phi0 = constants::g0_m_s2 * s.h_m[k];
                for (std::size_t i = 0; i < n; ++i) out[i] = scale * (phi0 + m_f0 * (v * m_x_m[i] - u * m_y_m[i]));
                break;
            }
            default:
                throw DataError(fmt::format("synth cannot make parameter {}", param_id));
        }
    }

    const std::vector<long>& levels() const noexcept { return m_levels; }

private:
    static void fill_at(const Column& c, double h, SiteLevels& s) {
        constexpr double dh = 50.0;
        s.t_k.push_back(c.temperature_k(h));
        s.u_m_s.push_back(c.u_m_s(h));
        s.v_m_s.push_back(c.v_m_s(h));
        // d/dlnp = (dH/dlnp) d/dH with dH/dlnp = -R T / g0.
        const double dhdlnp = -constants::r_air_j_kg_k * s.t_k.back() / constants::g0_m_s2;
        s.dudlnp.push_back(dhdlnp * (c.u_m_s(h + dh) - c.u_m_s(h - dh)) / (2 * dh));
        s.dvdlnp.push_back(dhdlnp * (c.v_m_s(h + dh) - c.v_m_s(h - dh)) / (2 * dh));
    }

    const SynthOptions& m_o;
    WeatherHistory m_weather;
    std::vector<long> m_levels;
    std::vector<double> m_x_m, m_y_m;
    double m_f0 = 0.0;
};

std::string stamp(UtcSeconds t) { return fmt::format("{:08d}_{:02d}", grib_date(t), grib_time(t) / 100); }

const char* param_name(long id) {
    switch (id) {
        case param_z:
            return "z";
        case param_gh:
            return "gh";
        case param_t:
            return "t";
        case param_u:
            return "u";
        case param_v:
            return "v";
    }
    return "?";
}

std::vector<FileJob> plan(const SynthOptions& o) {
    const long height_param = o.height_param == "gh" ? param_gh : param_z;
    const std::vector<long> params{height_param, param_t, param_u, param_v};
    std::vector<FileJob> jobs;
    std::map<std::string, std::size_t> by_path;
    auto add = [&](const fs::path& rel, const Field& f) {
        auto it = by_path.find(rel.string());
        if (it == by_path.end()) {
            it = by_path.emplace(rel.string(), jobs.size()).first;
            jobs.push_back({o.out_dir / rel, {}});
        }
        jobs[it->second].fields.push_back(f);
    };
    for (int d = 0; d < o.days; ++d) {
        const UtcSeconds day = o.start + d * seconds_per_day;
        std::vector<Field> fields;
        for (long h : o.analysis_hours) fields.push_back({"an", day + h * seconds_per_hour, 0, 0});
        for (long h : o.run_hours)
            for (long s : o.steps_h) fields.push_back({"fc", day + h * seconds_per_hour, s, 0});
        std::stable_sort(fields.begin(), fields.end(), [](const Field& a, const Field& b) { return a.base < b.base; });
        for (const Field& f : fields) {
            const std::string name = fmt::format("{}_{}", f.type, stamp(f.base));
            switch (o.layout) {
                case Layout::per_base:
                    add(fs::path(f.type) / (name + ".grib"), f);
                    break;
                case Layout::mixed:
                    add(fmt::format("{:08d}.grib", grib_date(day)), f);
                    break;
                case Layout::per_param:
                    for (long p : params) {
                        Field g = f;
                        g.param_id = p;
                        add(fs::path(f.type) / fmt::format("{}_{}.grib", name, param_name(p)), g);
                    }
                    break;
            }
        }
    }
    return jobs;
}

void write_file_atomically(const fs::path& path, const std::string& bytes) {
    create_output_folder(path.parent_path());
    const fs::path tmp = path.string() + ".part";
    {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        if (!out) throw DataError(fmt::format("cannot write {}", tmp.string()));
        out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        if (!out) throw DataError(fmt::format("cannot write {} (disk full?)", tmp.string()));
    }
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) throw DataError(fmt::format("cannot rename {} to {}: {}", tmp.string(), path.string(), ec.message()));
}

}  // namespace

std::optional<fs::path> first_existing_output(const SynthOptions& o) {
    if (const fs::path truth = o.out_dir / "truth.json"; fs::exists(truth)) return truth;
    for (const auto& j : plan(o))
        if (fs::exists(j.path)) return j.path;
    return std::nullopt;
}

SynthSummary write_archive(const SynthOptions& o) {
    if (o.days < 1) throw DataError(fmt::format("an archive needs at least one day, not {}", o.days));
    std::vector<long> leads = o.steps_h;
    for (long s : leads) o.truth.find(static_cast<double>(s), "u");  // every lead has a truth
    const std::vector<FileJob> jobs = plan(o);
    const fs::path truth_path = o.out_dir / "truth.json";
    if (!o.force)
        if (const auto existing = first_existing_output(o))
            throw DataError(fmt::format("{} exists and the archive is not to be overwritten", existing->string()));
    create_output_folder(o.out_dir);

    const Generator gen(o);
    // Time-correlated errors are drawn in one pass over the runs before the files are encoded in
    // parallel (a few numbers per level and forecast: the archive's size, not its bytes).
    std::map<std::pair<UtcSeconds, long>, Generator::ForecastErrors> correlated;
    if (!o.truth.time.independent) {
        std::vector<UtcSeconds> bases;
        for (int d = 0; d < o.days; ++d)
            for (long h : o.run_hours) bases.push_back(o.start + d * seconds_per_day + h * seconds_per_hour);
        std::sort(bases.begin(), bases.end());
        bases.erase(std::unique(bases.begin(), bases.end()), bases.end());
        correlated = gen.correlated_errors(bases);
    }
    const long height_param = o.height_param == "gh" ? param_gh : param_z;
    const std::vector<long> all_params{height_param, param_t, param_u, param_v};
    std::vector<std::vector<ErrorRow>> error_rows(jobs.size());
    std::vector<long> messages(jobs.size(), 0);
    std::vector<std::uintmax_t> bytes(jobs.size(), 0);
    std::atomic<std::size_t> next{0};
    std::mutex error_mutex;
    std::exception_ptr failure;
    std::mutex progress_mutex;
    long n_written = 0;

    auto worker = [&]() {
        try {
            ingest::GribWriter writer(o.edition, o.grid, o.bits_per_value);
            std::vector<double> values;
            std::string buffer;
            for (std::size_t j = next++; j < jobs.size(); j = next++) {
                buffer.clear();
                for (const Field& f : jobs[j].fields) {
                    std::vector<ErrorRow>* rows =
                        o.dump_errors && (f.param_id == 0 || f.param_id == height_param) ? &error_rows[j] : nullptr;
                    const SiteLevels s =
                        f.type == "an" ? gen.analysis(f.base)
                        : correlated.empty()
                            ? gen.forecast(f.base, f.step_h, gen.independent_errors(f.base, f.step_h), rows)
                            : gen.forecast(f.base, f.step_h, correlated.at({f.base, f.step_h}), rows);
                    for (long p : all_params) {
                        if (f.param_id != 0 && f.param_id != p) continue;
                        for (std::size_t k = 0; k < gen.levels().size(); ++k) {
                            gen.grid_values(s, k, p, values);
                            writer.encode({f.type, f.base, f.step_h, p, gen.levels()[k]}, values, buffer);
                            ++messages[j];
                        }
                    }
                }
                write_file_atomically(jobs[j].path, buffer);
                bytes[j] = buffer.size();
                if (o.on_progress) {
                    const std::lock_guard<std::mutex> lock(progress_mutex);
                    o.on_progress(++n_written, static_cast<long>(jobs.size()));
                }
            }
        } catch (...) {
            std::lock_guard<std::mutex> lock(error_mutex);
            if (!failure) failure = std::current_exception();
            next = jobs.size();
        }
    };
    const int n_threads = std::max(1, std::min<int>(o.threads, static_cast<int>(jobs.size())));
    {
        std::vector<std::jthread> threads;  // joined at the end of this block, on every path
        for (int i = 1; i < n_threads; ++i) threads.emplace_back(worker);
        worker();
    }
    if (failure) std::rethrow_exception(failure);

    SynthSummary summary;
    summary.n_files = static_cast<long>(jobs.size());
    for (std::size_t j = 0; j < jobs.size(); ++j) {
        summary.n_messages += messages[j];
        summary.n_bytes += bytes[j];
    }
    if (o.dump_errors) {
        std::vector<ErrorRow> all;
        for (auto& r : error_rows) all.insert(all.end(), r.begin(), r.end());
        std::sort(all.begin(), all.end(), [](const ErrorRow& a, const ErrorRow& b) {
            return std::tie(a.base, a.step_h, a.level_hpa) < std::tie(b.base, b.step_h, b.level_hpa);
        });
        std::string csv = "base_time,step_h,level_hpa,altitude_an_m,altitude_fc_m,du_m_s,dv_m_s,dt_k,dp_pa\n";
        for (const auto& r : all)
            csv += fmt::format("{},{},{},{:.3f},{:.3f},{:.6g},{:.6g},{:.6g},{:.6g}\n", format_iso8601(r.base), r.step_h,
                               r.level_hpa, r.z_an_m, r.z_fc_m, r.du, r.dv, r.dt, r.dp);
        write_file_atomically(o.out_dir / "errors.csv", csv);
    }
    nlohmann::ordered_json truth;
    truth["site"] = {{"lat_deg", o.site_lat_deg}, {"lon_deg", o.site_lon_deg}};
    truth["seed"] = o.seed;
    truth["start"] = format_date(o.start);
    truth["days"] = o.days;
    truth["edition"] = o.edition;
    truth["height_param"] = o.height_param;
    truth["levels_hpa"] = gen.levels();
    truth["steps_h"] = o.steps_h;
    truth["p_error_taper_above_m"] = p_error_taper_altitude_m;
    truth["error_definition"] =
        "forecast minus analysis at fixed geometric altitude; zero-mean Gaussian, autocorrelation r0*exp(-|dz|/z_m)";
    truth["models"] = o.truth.models_json();
    truth["time_correlation"] = o.truth.time_json();
    truth["files"] = summary.n_files;
    truth["messages"] = summary.n_messages;
    write_file_atomically(truth_path, truth.dump(2) + "\n");
    return summary;
}

}  // namespace bdisp::synth
