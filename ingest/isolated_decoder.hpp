#pragma once
// Decoding GRIB files in supervised worker processes (hostile GRIB, docs/robustness.md): ecCodes 2.28 crashes or hangs
// on some corrupt messages that pass every cheap check; a worker that dies by a signal or runs past the timeout costs
// its file, never the run. docs/robustness.md.

#include "ingest/grib_decoder.hpp"

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace bdisp::ingest {

struct IsolationOptions {
    /// The executable run as `EXE decode-worker` (the bdisp binary: /proc/self/exe in bdisp).
    std::filesystem::path worker_executable = "/proc/self/exe";
    /// A file whose decoding takes longer is stopped (its worker killed) and fails, seconds, > 0.
    double timeout_s = 60.0;
};

/// Worker processes (`EXE decode-worker`, a fresh process started by posix_spawn, talking over a
/// Unix socket), each running one request at a time under the supervision of the calling thread.
/// Thread-safe: each calling thread takes an idle worker or starts one (the pool grows to the
/// number of threads calling at once); a worker is kept for the next requests until it fails.
class WorkerPool {
public:
    /// Throws DataError for a timeout that is not positive.
    explicit WorkerPool(IsolationOptions isolation = {});
    ~WorkerPool();
    WorkerPool(const WorkerPool&) = delete;
    WorkerPool& operator=(const WorkerPool&) = delete;

    /// Runs the request `kind` (a handler of run_decode_worker) on `payload`, about the file
    /// `file`, in a worker, and returns the handler's result. Throws what the handler threw
    /// (DataError or GribError, with the same sentence), and DataError "ecCodes crashed on
    /// message N of FILE (signal S)" when the worker dies by a signal, "decoding FILE stopped after
    /// T s (at message N)" on the timeout.
    std::string call(char kind, const std::string& payload, const std::string& file) const;

    /// Worker processes started so far (for tests and benchmarks).
    long n_workers_started() const;
    const IsolationOptions& options() const noexcept { return m_isolation; }

    struct Worker;

private:
    IsolationOptions m_isolation;
    mutable std::mutex m_mutex;
    mutable std::vector<std::unique_ptr<Worker>> m_idle;
    mutable long m_started = 0;
};

/// The same results as SiteDecoder::decode_file and decode_sites (bit for bit: the worker runs
/// those functions and sends its doubles as bytes), each file decoded in a worker process of a
/// WorkerPool. Thread-safe.
class IsolatedDecoder {
public:
    IsolatedDecoder(double site_lat_deg, double site_lon_deg, DecodeOptions options, IsolationOptions isolation = {});
    /// Decodes in the workers of `workers` (shared with other decoders).
    IsolatedDecoder(double site_lat_deg, double site_lon_deg, DecodeOptions options,
                    std::shared_ptr<const WorkerPool> workers);
    /// Several sites, decoded from one read of each file (SiteDecoder::decode_sites).
    IsolatedDecoder(std::vector<SitePosition> sites, DecodeOptions options, IsolationOptions isolation = {});

    /// Decodes the file in a worker (of a decoder of several sites: the first site's result).
    /// Throws what decode_file throws (DataError, GribError with the same sentence), and what
    /// WorkerPool::call throws for a crash or a timeout.
    FileDecodeResult decode_file(const std::filesystem::path& path,
                                 const std::optional<ReferenceWindow>& window = std::nullopt) const;
    /// Every site's result (SiteDecoder::decode_sites); throws as decode_file.
    SitesDecodeResult decode_sites(const std::filesystem::path& path,
                                   const std::optional<ReferenceWindow>& window = std::nullopt) const;

    /// Worker processes started so far (for tests and benchmarks).
    long n_workers_started() const { return m_workers->n_workers_started(); }

private:
    std::vector<SitePosition> m_sites;
    DecodeOptions m_options;
    std::shared_ptr<const WorkerPool> m_workers;
};

/// A request the worker runs: its payload in, its result out; `on_message(N)` is called before
/// message N is read (the supervisor names it when the worker dies). Throws bdisp::Error for a file
/// that fails.
using WorkerHandler =
    std::function<std::string(const std::string& payload, const std::function<void(long)>& on_message)>;

/// The request kind of IsolatedDecoder (SiteDecoder::decode_sites), built into every worker.
inline constexpr char site_decode_request = 'S';

/// The worker's side: reads requests from fd, runs each with the handler of its kind (the site
/// decode, and `handlers`: bdisp adds the forecast lattice decode of predict, forecast/forecast_profiles.hpp),
/// writes the results, until the other end closes. Returns the process exit status (0). bdisp's
/// `decode-worker` runs it on fd 3.
int run_decode_worker(int fd, const std::map<char, WorkerHandler>& handlers = {});

}  // namespace bdisp::ingest
