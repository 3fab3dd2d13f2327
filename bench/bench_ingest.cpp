// The whole of `bdisp ingest` (decode on worker threads + one SQLite writer, a fresh catalog)
// against the floor: a loop that only opens each message of the same files with ecCodes and reads
// all its values. The archive is written by `bdisp synth` (small area around the site, 37 levels,
// u v t z, an and fc), at least 20 000 messages by default.
//
//   bench_ingest [--days N] [--dir DIR] [--threads T]
// Prints messages per second of the floor and of ingest (T threads and 1 thread), and the ratios;
// and ingest --no-isolation (decoding in the ingest process), the cost of the worker processes.

#include "bench/grib_floor.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void run_or_die(const std::string& cmd) {
    if (std::system(cmd.c_str()) != 0) {
        std::fprintf(stderr, "bench_ingest: failed: %s\n", cmd.c_str());
        std::exit(1);
    }
}

double ingest_run(const fs::path& dir, int threads, const std::string& extra = "") {
    const fs::path db = dir / "bench.sqlite";
    for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(db.string() + suffix);
    const auto t0 = std::chrono::steady_clock::now();
    run_or_die("'" BDISP_BINARY "' ingest --no-progress --db '" + db.string() +
               "' --site bench --lat 39.93 --lon 9.70 --threads " + std::to_string(threads) + " " + extra + " '" +
               (dir / "archive").string() + "' 2>'" + (dir / "ingest.log").string() + "'");
    return seconds_since(t0);
}

}  // namespace

int main(int argc, char** argv) {
    int days = 9, threads = 2;
    fs::path dir = fs::temp_directory_path() / "bdisp_bench_ingest";
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i];
        if (a == "--days")
            days = std::atoi(argv[i + 1]);
        else if (a == "--dir")
            dir = argv[i + 1];
        else if (a == "--threads")
            threads = std::atoi(argv[i + 1]);
    }
    fs::create_directories(dir);
    fs::remove_all(dir / "archive");  // an archive of more days would stay around with --force
    run_or_die("'" BDISP_BINARY "' synth --seed 1 --days " + std::to_string(days) + " --out '" +
               (dir / "archive").string() + "' >/dev/null");
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(dir / "archive"))
        if (e.is_regular_file() && e.path().extension() != ".json") files.push_back(e.path());
    std::sort(files.begin(), files.end());

    long n = 0;
    bdisp::bench::floor_loop(files, n);  // warm the page cache
    double t_floor = 1e300, t_ingest = 1e300, t_ingest1 = 1e300, t_inproc = 1e300;
    for (int rep = 0; rep < 2; ++rep) {
        t_floor = std::min(t_floor, bdisp::bench::floor_loop(files, n));
        t_ingest = std::min(t_ingest, ingest_run(dir, threads));
        t_ingest1 = std::min(t_ingest1, ingest_run(dir, 1));
        t_inproc = std::min(t_inproc, ingest_run(dir, threads, "--no-isolation"));
    }
    const double floor_rate = static_cast<double>(n) / t_floor;
    std::printf("archive: %zu files, %ld messages (bdisp synth --days %d)\n", files.size(), n, days);
    std::printf("floor (open + read values, 1 thread): %8.0f messages/s\n", floor_rate);
    std::printf("bdisp ingest --threads %d:             %8.0f messages/s  (%.2fx the floor)\n", threads,
                static_cast<double>(n) / t_ingest, t_floor / t_ingest);
    std::printf("bdisp ingest --threads 1:             %8.0f messages/s  (%.2fx the floor)\n",
                static_cast<double>(n) / t_ingest1, t_floor / t_ingest1);
    // The cost of decoding in supervised worker processes (the default) against --no-isolation.
    std::printf("bdisp ingest --threads %d --no-isolation: %8.0f messages/s  (isolation costs %+.1f%%)\n", threads,
                static_cast<double>(n) / t_inproc, 100.0 * (t_ingest / t_inproc - 1.0));
    return 0;
}
