// bdisp ingest: walks the inputs, decodes GRIB files on worker threads (ingest::SiteDecoder) and
// writes each file into the catalog, in batches of files per transaction (pipeline::ingest_files).
// docs/catalog.md.

#include "tools/cmd_ingest.hpp"
#include "tools/atmosphere_source.hpp"
#include "tools/options.hpp"
#include "tools/progress.hpp"
#include "tools/site_list.hpp"

#include "core/error.hpp"
#include "db/catalog.hpp"
#include "ingest/grib_decoder.hpp"
#include "ingest/grib_file.hpp"
#include "ingest/isolated_decoder.hpp"
#include "ingest/profile_assembler.hpp"
#include "pipeline/ingest_run.hpp"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <ctime>
#include <fstream>

namespace bdisp::tools {
namespace {

namespace fs = std::filesystem;

fs::path normal_absolute(const fs::path& p) { return fs::absolute(p).lexically_normal(); }

class IngestCommand : public Command {
public:
    IngestCommand() : Command("ingest", "decode GRIB forecasts and analyses into site profiles in the catalog") {
        m_app.add_option("--db", m_db, "catalog file (SQLite), created when absent")->required();
        auto* site = m_app.add_option("--site", m_site, "launch site name; created on first use");
        auto* lat =
            m_app
                .add_option("--lat-deg,--lat", m_lat, "site latitude, degrees north (-90..90); no default: with --site")
                ->check(number_range(-90.0, 90.0));
        auto* lon =
            m_app
                .add_option("--lon-deg,--lon", m_lon,
                            "site longitude, degrees east (-180..360, either convention); no default: with --site")
                ->check(number_range(-180.0, 360.0));
        m_app
            .add_option("--sites", m_sites_file,
                        "CSV of sites (header name,lat_deg,lon_deg; lat,lon accepted), in place of --site, "
                        "--lat-deg and --lon-deg: each file is read once for all of them, each site's profiles "
                        "stored as --site would")
            ->excludes(site)
            ->excludes(lat)
            ->excludes(lon);
        m_app
            .add_option("--interp", m_interp,
                        "horizontal interpolation: bilinear (regular grids; inverse-distance over the 4 nearest "
                        "points on reduced grids) or nearest (ecCodes' nearest point)")
            ->check(CLI::IsMember({"bilinear", "nearest"}))
            ->capture_default_str();
        m_app.add_flag("--analysis-from-step0", m_analysis_from_step0, "forecasts at step 0 stand in for analyses");
        m_app.add_option("--threads", m_threads, "decoding threads (1..64); one writer either way")
            ->check(number_range(1, 64))
            ->capture_default_str();
        add_isolation_options(m_app, m_decode_timeout_s, m_no_isolation, "the file");
        m_progress.add_options(m_app);
        add_summary_format_option(m_app, m_format, "the run summary stored in the catalog, with run and site");
        m_app
            .add_option("PATH", m_paths,
                        "GRIB files, or folders walked recursively for .grib .grib1 .grib2 .grb files and files "
                        "without extension that start with GRIB")
            ->required();
    }

protected:
    void validate() override {
        if (!m_sites_file.empty()) return;
        for (const char* flag : {"--site", "--lat-deg", "--lon-deg"})
            if (m_app.count(flag) == 0)
                throw UsageError(fmt::format("{} is required (or --sites with a CSV of sites)", flag));
    }

public:
    int run() override {
        // Inputs first: a typo in a path fails before the catalog is touched.
        std::vector<fs::path> files;
        std::vector<std::string> empty_dirs;
        for (const auto& arg : m_paths) {
            const fs::path p(arg);
            std::error_code ec;
            if (fs::is_directory(p, ec)) {
                std::vector<fs::path> others;
                auto found = ingest::grib_files_under(p, &others);
                if (found.empty())
                    empty_dirs.push_back(arg);
                else if (!others.empty())
                    say(ingest::not_grib_note(p, others));
                for (auto& f : found) files.push_back(normal_absolute(f));
            } else if (fs::exists(p, ec)) {
                files.push_back(normal_absolute(p));
            } else {
                throw DataError("the input " + arg + " does not exist");
            }
        }
        for (const auto& d : empty_dirs)
            say("no GRIB files in the folder {} (looked for .grib .grib1 .grib2 .grb and files "
                "without extension starting with GRIB)",
                d);

        if (files.empty()) {
            say("0 files: nothing to ingest; the catalog {} was not touched", m_db);
            return 1;
        }
        std::vector<SiteRow> rows;
        if (m_sites_file.empty())
            rows.push_back({m_site, m_lat, m_lon});
        else
            rows = read_site_list(m_sites_file);
        std::vector<ingest::SitePosition> positions;
        positions.reserve(rows.size());
        for (const SiteRow& r : rows) positions.push_back({r.lat_deg, r.lon_deg});

        ingest::DecodeOptions dopt;
        dopt.interp = m_interp == "nearest" ? ingest::InterpMethod::nearest : ingest::InterpMethod::bilinear;
        dopt.analysis_from_step0 = m_analysis_from_step0;
        // Each file is decoded in a supervised worker process: a crash or hang inside ecCodes costs
        // that file, never the run (hostile GRIB, docs/robustness.md).
        ingest::IsolationOptions isolation;
        isolation.timeout_s = m_decode_timeout_s;
        const ingest::IsolatedDecoder isolated(positions, dopt, isolation);
        const ingest::SiteDecoder in_process(positions, dopt);
        // One decode of the file for every site; the notes are kept with each site's sources row
        // (bdisp sources shows them) and said after the run (pipeline::IngestSummary::notes).
        auto decode_one = [&](const fs::path& path) {
            ingest::SitesDecodeResult all =
                m_no_isolation ? in_process.decode_sites(path) : isolated.decode_sites(path);
            std::vector<pipeline::SiteDecoded> out(all.sites.size());
            for (std::size_t k = 0; k < all.sites.size(); ++k) {
                if (!all.errors[k].empty()) {
                    out[k].error = std::move(all.errors[k]);
                    continue;
                }
                ingest::FileDecodeResult& r = all.sites[k];
                std::vector<std::string> notes;
                for (const auto& n : r.notes) notes.push_back(fmt::format("{}, {}", r.path, n));
                if (std::string none = ingest::nothing_used_text(r); !none.empty()) notes.push_back(std::move(none));
                out[k].decoded = decode(std::move(r));
                out[k].decoded.notes = std::move(notes);
            }
            return out;
        };

        pipeline::IngestOptions iopt;
        iopt.n_threads = m_threads;
        iopt.decode_options = fmt::format("interp={} analysis_from_step0={}", m_interp, m_analysis_from_step0 ? 1 : 0);
        iopt.peers = peers();
        // A rank other than 0 of an MPI run decodes its share and sends it to rank 0, which alone
        // opens the catalog (docs/cluster.md).
        if (iopt.peers && iopt.peers->rank() != 0) {
            pipeline::serve_decodes(files, rows.size(), decode_one, iopt);
            return 0;
        }
        db::Catalog catalog(m_db, db::OpenMode::create);
        std::vector<db::Site> sites;
        sites.reserve(rows.size());
        for (const SiteRow& r : rows) sites.push_back(catalog.ensure_site(r.name, r.lat_deg, r.lon_deg));

        nlohmann::json options = {{"db", m_db},
                                  {"interp", m_interp},
                                  {"analysis_from_step0", m_analysis_from_step0},
                                  {"threads", m_threads},
                                  {"ranks", iopt.peers ? iopt.peers->size() : 1}};
        if (m_sites_file.empty()) {
            options["site"] = m_site;
            options["lat_deg"] = m_lat;
            options["lon_deg"] = m_lon;
        } else {
            options["sites"] = m_sites_file;
            nlohmann::json list = nlohmann::json::array();
            for (const SiteRow& r : rows)
                list.push_back({{"name", r.name}, {"lat_deg", r.lat_deg}, {"lon_deg", r.lon_deg}});
            options["site_list"] = list;
        }
        const auto now = [] { return static_cast<UtcSeconds>(std::time(nullptr)); };
        const std::int64_t run_id =
            catalog.begin_run({BDISP_VERSION, "ingest", options.dump(), nlohmann::json(m_paths).dump(), now()});

        ProgressLine line("ingest", m_progress.enabled());
        pipeline::IngestProgress last;
        auto on_progress = [&](const pipeline::IngestProgress& p) {
            last = p;
            const double s = std::max(p.seconds, 1e-9);
            line.update(
                fmt::format("files {}/{}  messages {}  profiles {}  {:.0f} msg/s  {:.1f} files/s", p.n_files_done,
                            p.n_files_total, p.n_messages, p.n_profiles, p.n_messages / s, p.n_files_done / s),
                p.n_files_done >= p.n_files_total);
        };
        auto on_error = [&](const std::string& msg) { say(msg); };  // say() erases the progress line first

        pipeline::IngestSummary sum;
        try {
            sum = pipeline::ingest_sites(
                catalog, sites, files, decode_one,
                [](const ProfileKey& key, const std::vector<FieldValue>& values) {
                    ingest::AssemblyResult r = ingest::assemble_profile(key, values);
                    return db::AssembledProfile{std::move(r.profile), r.missing_text()};
                },
                iopt, run_id, on_progress, on_error);
        } catch (const DbError&) {
            // The catalog itself failed (disk full, locked): every file before stays committed.
            line.clear();
            say("stopped after {} of {} files ({} messages, {} profiles stored); the "
                "files before are in the catalog, a re-run goes on from there",
                last.n_files_committed, files.size(), last.n_messages_committed, last.n_profiles_committed);
            throw;
        }
        line.finish();

        for (const auto& n : sum.notes) say(n);
        constexpr std::size_t max_listed = 10;
        for (std::size_t i = 0; i < sum.incomplete.size() && i < max_listed; ++i) {
            const auto& k = sum.incomplete[i].key;
            say("{}incomplete profile {} {} +{} h{}: missing {}",
                rows.size() > 1 ? fmt::format("site '{}': ", sum.incomplete_site[i]) : std::string(), to_string(k.kind),
                format_iso8601(k.base_time), k.step_h,
                k.ensemble_number != 0 ? fmt::format(" member {}", k.ensemble_number) : std::string(),
                sum.incomplete[i].missing);
        }
        if (sum.incomplete.size() > max_listed)
            say("... and {} more incomplete profiles (kept aside until a file completes them)",
                sum.incomplete.size() - max_listed);

        // Files that decode but hold no field bdisp uses give no profile: when that is every file
        // decoded, the run has stored nothing and says so.
        const long n_decoded = sum.n_files_decoded;
        const bool nothing_used = n_decoded > 0 && sum.n_files_decoded_used == 0;
        if (nothing_used)
            fmt::print(
                stderr,
                "bdisp ingest: nothing was stored: no message of the {} file{} decoded gave a value bdisp uses\n",
                n_decoded, n_decoded == 1 ? "" : "s");
        const int exit_code = (sum.n_failed > 0 || !empty_dirs.empty() || nothing_used) ? 1 : 0;
        say("{} files{}: {} ok, {} failed, {} skipped (unchanged); {} messages; {} profiles "
            "stored, {} incomplete{}; {:.2f} s",
            sum.n_files,
            sum.n_sites > 1 ? fmt::format(" for {} sites (counts of file-site pairs)", sum.n_sites) : std::string(),
            sum.n_ok, sum.n_failed, sum.n_skipped, sum.n_messages, sum.n_profiles_stored, sum.n_incomplete,
            sum.n_incomplete_site != sum.n_incomplete
                ? fmt::format(" ({} in the catalog for the site)", sum.n_incomplete_site)
                : std::string(),
            sum.seconds);
        const nlohmann::json summary = {{"files", sum.n_files},           {"ok", sum.n_ok},
                                        {"failed", sum.n_failed},         {"skipped", sum.n_skipped},
                                        {"replaced", sum.n_replaced},     {"messages", sum.n_messages},
                                        {"values", sum.n_values},         {"profiles_stored", sum.n_profiles_stored},
                                        {"incomplete", sum.n_incomplete}, {"incomplete_site", sum.n_incomplete_site},
                                        {"seconds", sum.seconds},         {"writer_seconds", sum.writer_seconds},
                                        {"empty_folders", empty_dirs}};
        catalog.end_run(run_id, now(), exit_code, summary.dump());
        if (m_format == "json") {
            // The run's summary as the catalog stores it (runs.summary), with the run's number and
            // site (or, with --sites, the sites).
            nlohmann::json j = summary;
            j["run"] = run_id;
            if (m_sites_file.empty()) {
                j["site"] = m_site;
            } else {
                j["sites"] = nlohmann::json::array();
                for (const SiteRow& r : rows) j["sites"].push_back(r.name);
            }
            fmt::print("{}\n", j.dump(2));
        }
        return exit_code;
    }

private:
    static db::DecodedFile decode(ingest::FileDecodeResult r) {
        db::DecodedFile d;
        d.values = std::move(r.values);
        d.n_messages = r.n_messages;
        d.n_skipped = r.n_skipped;
        d.content_hash = std::move(r.content_hash);
        return d;
    }

    std::string m_db;
    std::string m_site;
    std::string m_sites_file;
    double m_lat = 0.0;
    double m_lon = 0.0;
    std::string m_interp = "bilinear";
    bool m_analysis_from_step0 = false;
    int m_threads = 2;
    double m_decode_timeout_s = 60.0;
    bool m_no_isolation = false;
    ProgressFlags m_progress;
    std::string m_format = "table";
    std::vector<std::string> m_paths;
};

}  // namespace

std::unique_ptr<Command> make_ingest_command() { return std::make_unique<IngestCommand>(); }

}  // namespace bdisp::tools
