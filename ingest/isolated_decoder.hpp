#pragma once
// Decoding GRIB files in supervised worker processes (issue 14): ecCodes 2.28 crashes or hangs on
// some corrupt messages that pass every cheap check; a worker that dies by a signal or runs past
// the timeout costs its file, never the run. docs/robustness.md.

#include "ingest/grib_decoder.hpp"

#include <filesystem>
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

/// The same results as SiteDecoder::decode_file (bit for bit: the worker runs that function and
/// sends its doubles as bytes), each file decoded in a worker process. Thread-safe: each calling
/// thread uses its own worker at a time (a pool grows to the number of threads calling at once);
/// a worker is started on first use and kept for the next files until it fails.
class IsolatedDecoder {
public:
    IsolatedDecoder(double site_lat_deg, double site_lon_deg, DecodeOptions options, IsolationOptions isolation = {});
    ~IsolatedDecoder();
    IsolatedDecoder(const IsolatedDecoder&) = delete;
    IsolatedDecoder& operator=(const IsolatedDecoder&) = delete;

    /// Decodes the file in a worker. Throws what decode_file throws (DataError, GribError with the
    /// same sentence), and DataError "ecCodes crashed on message N of FILE (signal S)" when the
    /// worker dies by a signal, "decoding FILE stopped after T s (at message N)" on the timeout.
    FileDecodeResult decode_file(const std::filesystem::path& path) const;

    /// Worker processes started so far (for tests and benchmarks).
    long n_workers_started() const;

    struct Worker;

private:
    double m_lat, m_lon;
    DecodeOptions m_options;
    IsolationOptions m_isolation;
    mutable std::mutex m_mutex;
    mutable std::vector<std::unique_ptr<Worker>> m_idle;
    mutable long m_started = 0;
};

/// The worker's side: reads requests from fd, decodes, writes the results, until the other end
/// closes. Returns the process exit status (0). bdisp's `decode-worker` runs it on fd 3.
int run_decode_worker(int fd);

}  // namespace bdisp::ingest
