// The whole of `bdisp ingest` (decode on worker threads + one SQLite writer, a fresh catalog)
// against the floor: a loop that only opens each message of the same files with ecCodes and reads
// all its values. The archive is written by `bdisp synth` (small area around the site, 37 levels,
// u v t z, an and fc), at least 20 000 messages by default.
//
//   bench_ingest [--days N] [--dir DIR] [--threads T]
// Prints messages per second of the floor and of ingest (T threads and 1 thread), and the ratios;
// and ingest --no-isolation (decoding in the ingest process), the cost of the worker processes.
//
//   bench_ingest --packings [--ni 1440] [--nj 721] [--messages 24] [--files 8] [--dir DIR]
// What each packing costs on global fields (docs/ingest.md): for each of GRIB2 simple,
// GRIB1 simple, GRIB2 simple with a bitmap, GRIB2 complex, GRIB2 CCSDS and GRIB2 JPEG 2000 (all 16
// bits, ni x nj points, 0.25 degrees by default), a file of t fields written with ecCodes, then in
// the same run, the best of three: the full ecCodes decode loop (the baseline), ecCodes element
// access of the 4 stencil points, and bdisp's site decode (SiteDecoder::decode_file, one thread,
// bilinear) with the byte floor and reading every message whole; messages per second and the
// ratios to the baseline. Then, end to end on GRIB2 and GRIB1 simple packing (--files F files of
// the same shape, 8 by default, distinct dates): the whole `bdisp ingest` (process start, hashes,
// decode, catalog) on 1 and 2 threads, against the full decode loop, ecCodes element access,
// `grib_get -l` (ecCodes' nearest points) and `cdo remapbil` to the site (Debian's cdo; skipped
// when it is not installed) over the same files, and the peak RSS of each process (wait4); each
// by wall time and by CPU time (user + system, with the children's: bdisp's decode workers).

#include "bench/grib_floor.hpp"
#include "ingest/grib_decoder.hpp"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <functional>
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

// Wall seconds and peak RSS (MiB, of the shell and what it waited for: wait4's rusage) of `cmd`
// run by /bin/sh; exits when it fails.
struct Timed {
    double seconds = 0.0;
    double peak_rss_mib = 0.0;
    double cpu_seconds = 0.0;  ///< user + system of the process and of its children (wait4)
};

// CPU seconds (user + system) of this process so far.
double cpu_now() {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

Timed run_timed(const std::string& cmd) {
    const auto t0 = std::chrono::steady_clock::now();
    const pid_t pid = fork();
    if (pid == 0) {
        execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    int status = 0;
    rusage usage{};
    if (pid < 0 || wait4(pid, &status, 0, &usage) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        std::fprintf(stderr, "bench_ingest: failed: %s\n", cmd.c_str());
        std::exit(1);
    }
    auto sec = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); };
    return {seconds_since(t0), static_cast<double>(usage.ru_maxrss) / 1024.0,
            sec(usage.ru_utime) + sec(usage.ru_stime)};
}

// Appends (not "'" + s: g++ 12 at -O3 raises a false -Wrestrict on a literal + a temporary string).
std::string quoted(const fs::path& p) {
    std::string out(1, '\'');
    out += p.string();
    out += '\'';
    return out;
}

// Wall seconds of one bdisp ingest of dir/archive into a fresh catalog; peak_rss_mib takes the
// largest peak RSS seen.
double ingest_run(const fs::path& dir, int threads, double& peak_rss_mib, const std::string& extra = "") {
    const fs::path db = dir / "bench.sqlite";
    for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(db.string() + suffix);
    const Timed t =
        run_timed("'" BDISP_BINARY "' ingest --no-progress --db '" + db.string() +
                  "' --site bench --lat 39.93 --lon 9.70 --threads " + std::to_string(threads) + " " + extra + " '" +
                  (dir / "archive").string() + "' 2>'" + (dir / "ingest.log").string() + "'");
    peak_rss_mib = std::max(peak_rss_mib, t.peak_rss_mib);
    return t.seconds;
}

// A file of n t fields on pressure levels, global, ni x nj points, 16 bits, in `packing` (an ecCodes
// packingType) of `edition`, with a bitmap (one point in 97 missing) when asked. False when this
// ecCodes cannot write that packing.
bool write_packed_file(const fs::path& path, int edition, const char* packing, bool bitmap, long n, long ni, long nj,
                       long date = 20240101) {
    using bdisp::ingest::check;
    std::FILE* out = std::fopen(path.c_str(), "wb");
    if (out == nullptr) return false;
    const double step = 360.0 / static_cast<double>(ni);
    std::vector<double> v(static_cast<std::size_t>(ni * nj));
    bool ok = true;
    for (long k = 0; k < n && ok; ++k) {
        bdisp::ingest::CodesHandle h(
            codes_grib_handle_new_from_samples(nullptr, edition == 2 ? "regular_ll_pl_grib2" : "regular_ll_pl_grib1"));
        auto set_long = [&](const char* key, long x) { check(codes_set_long(h.get(), key, x), "set", "", 0, key); };
        auto set_double = [&](const char* key, double x) {
            check(codes_set_double(h.get(), key, x), "set", "", 0, key);
        };
        if (edition == 2) set_long("typeOfProcessedData", 0);  // an analysis (the sample's 2, "af", is skipped)
        set_long("paramId", 130);
        set_long("level", 1000 - 25 * k);
        set_long("dataDate", date);
        set_long("Ni", ni);
        set_long("Nj", nj);
        set_double("latitudeOfFirstGridPointInDegrees", 90.0);
        set_double("latitudeOfLastGridPointInDegrees", -90.0);
        set_double("longitudeOfFirstGridPointInDegrees", 0.0);
        set_double("longitudeOfLastGridPointInDegrees", 360.0 - step);
        set_double("iDirectionIncrementInDegrees", step);
        set_double("jDirectionIncrementInDegrees", 180.0 / static_cast<double>(nj - 1));
        set_long("bitsPerValue", 16);
        for (std::size_t i = 0; i < v.size(); ++i)
            v[i] = 220.0 + 0.1 * static_cast<double>(k) + 30.0 * std::sin(0.001 * static_cast<double>(i)) +
                   5.0 * std::cos(0.37 * static_cast<double>(i % 1440));
        if (bitmap) {
            set_long("bitmapPresent", 1);
            for (std::size_t i = 0; i < v.size(); i += 97) v[i] = 9999.0;
        }
        size_t len = std::strlen(packing);
        if (codes_set_string(h.get(), "packingType", packing, &len) != CODES_SUCCESS) ok = false;
        if (ok && codes_set_double_array(h.get(), "values", v.data(), v.size()) != CODES_SUCCESS) ok = false;
        const void* buf = nullptr;
        size_t size = 0;
        if (ok && codes_get_message(h.get(), &buf, &size) == CODES_SUCCESS)
            std::fwrite(buf, 1, size, out);
        else
            ok = false;
    }
    std::fclose(out);
    return ok;
}

// Seconds of `fn` over the file, best of 3 after a warm-up run.
double best_of_3(const std::function<long()>& fn, long& n) {
    n = fn();
    double best = 1e300;
    for (int rep = 0; rep < 3; ++rep) {
        const auto t0 = std::chrono::steady_clock::now();
        n = fn();
        best = std::min(best, seconds_since(t0));
    }
    return best;
}

std::string fmt_name(const char* head, long k, const char* tail) {
    std::string out(head);
    out += std::to_string(k);
    out += tail;
    return out;
}

// Element access of 4 points of every message of `files`; returns the messages read.
long element_loop(const std::vector<fs::path>& files, const int (&idx)[4]) {
    long m = 0;
    double v[4];
    for (const fs::path& file : files) {
        std::FILE* in = std::fopen(file.c_str(), "rb");
        int rc = 0;
        while (codes_handle* h = codes_handle_new_from_file(nullptr, in, PRODUCT_GRIB, &rc)) {
            bdisp::ingest::CodesHandle owned(h);
            bdisp::ingest::check(codes_get_double_elements(h, "values", idx, 4, v), "elements");
            ++m;
        }
        std::fclose(in);
    }
    return m;
}

// The whole of bdisp ingest and the tools a user has at hand, on n_files global files of one
// simple packing (the site at 45 N 9 E, as the decode loops above).
void end_to_end(const fs::path& dir, int edition, long ni, long nj, long n_messages, long n_files,
                const int (&idx)[4]) {
    const fs::path folder = dir / fmt_name("e2e_grib", edition, "");
    fs::remove_all(folder);
    fs::create_directories(folder);
    std::vector<fs::path> files;
    for (long f = 0; f < n_files; ++f) {
        files.push_back(folder / fmt_name("global_", f, ".grib"));
        if (!write_packed_file(files.back(), edition, "grid_simple", false, n_messages, ni, nj, 20240101 + f)) {
            std::printf("GRIB%d simple: this ecCodes cannot write it\n", edition);
            return;
        }
    }
    std::string all;
    for (const auto& f : files) {
        all += ' ';
        all += quoted(f);
    }
    long n = 0;
    (void)bdisp::bench::floor_loop(files, n);  // warm the page cache
    double t_full = 1e300, t_elem = 1e300, c_full = 1e300, c_elem = 1e300;
    for (int rep = 0; rep < 2; ++rep) {
        double c0 = cpu_now();
        t_full = std::min(t_full, bdisp::bench::floor_loop(files, n));
        c_full = std::min(c_full, cpu_now() - c0);
        c0 = cpu_now();
        const auto t0 = std::chrono::steady_clock::now();
        (void)element_loop(files, idx);
        t_elem = std::min(t_elem, seconds_since(t0));
        c_elem = std::min(c_elem, cpu_now() - c0);
    }
    const fs::path db = dir / "e2e.sqlite";
    auto ingest = [&](int threads) {
        Timed best{1e300, 0.0, 1e300};
        for (int rep = 0; rep < 2; ++rep) {
            for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(db.string() + suffix);
            const Timed t = run_timed("'" BDISP_BINARY "' ingest --no-progress --db " + quoted(db) +
                                      " --site bench --lat-deg 45 --lon-deg 9 --threads " + std::to_string(threads) +
                                      " " + quoted(folder) + " 2>/dev/null");
            best.seconds = std::min(best.seconds, t.seconds);
            best.cpu_seconds = std::min(best.cpu_seconds, t.cpu_seconds);
            best.peak_rss_mib = std::max(best.peak_rss_mib, t.peak_rss_mib);
        }
        return best;
    };
    const Timed i1 = ingest(1), i2 = ingest(2);
    const Timed grib_get = run_timed("grib_get -l 45,9,4" + all + " >/dev/null");
    const bool have_cdo = std::system("command -v cdo >/dev/null 2>&1") == 0;
    Timed cdo;
    if (have_cdo) {
        std::string loop =
            "for f in" + all + "; do cdo -s -outputtab,value -remapbil,lon=9_lat=45 \"$f\" || exit 1; done";
        cdo = run_timed(loop + " >/dev/null");
    }
    const double rate = static_cast<double>(n);
    // Wall and CPU (user + system, the processes' own and their children's) against the full
    // decode's of this run: on a shared machine the CPU figure is the one to trust.
    auto row = [&](const char* what, double seconds, double cpu, double rss) {
        std::printf("  %-34s %9.0f  %7.2fx | %9.0f  %7.2fx  %7.2fx", what, rate / seconds, t_full / seconds, rate / cpu,
                    c_full / cpu, c_elem / cpu);
        if (rss > 0) std::printf("  %6.0f MiB", rss);
        std::printf("\n");
    };
    std::printf(
        "GRIB%d simple, end to end: %ld files, %ld messages, %.0f MB; messages/s and x the full decode by wall "
        "| by CPU, x the full decode and x element access, peak RSS\n",
        edition, n_files, n, [&] {
            double b = 0;
            for (const auto& f : files) b += static_cast<double>(fs::file_size(f));
            return b / 1e6;
        }());
    row("full decode loop (1 thread)", t_full, c_full, 0);
    row("element access, 4 points", t_elem, c_elem, 0);
    row("bdisp ingest --threads 1", i1.seconds, i1.cpu_seconds, i1.peak_rss_mib);
    row("bdisp ingest --threads 2", i2.seconds, i2.cpu_seconds, i2.peak_rss_mib);
    row("grib_get -l 45,9,4", grib_get.seconds, grib_get.cpu_seconds, grib_get.peak_rss_mib);
    if (have_cdo)
        row("cdo remapbil to the site (per file)", cdo.seconds, cdo.cpu_seconds, cdo.peak_rss_mib);
    else
        std::printf("  cdo: not installed (./run bench installs it)\n");
    if (!std::getenv("BDISP_BENCH_KEEP")) fs::remove_all(folder);
    for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(db.string() + suffix);
}

int packings(const fs::path& dir, long ni, long nj, long n_messages, long n_files) {
    fs::create_directories(dir);
    struct Case {
        const char* name;
        int edition;
        const char* packing;
        bool bitmap;
    };
    const Case cases[] = {
        {"GRIB2 simple", 2, "grid_simple", false},         {"GRIB1 simple", 1, "grid_simple", false},
        {"GRIB2 simple + bitmap", 2, "grid_simple", true}, {"GRIB2 complex", 2, "grid_complex", false},
        {"GRIB2 CCSDS", 2, "grid_ccsds", false},           {"GRIB2 JPEG 2000", 2, "grid_jpeg", false}};
    const int idx[4] = {static_cast<int>(ni * (nj / 4) + ni / 40), static_cast<int>(ni * (nj / 4) + ni / 40 + 1),
                        static_cast<int>(ni * (nj / 4 + 1) + ni / 40),
                        static_cast<int>(ni * (nj / 4 + 1) + ni / 40 + 1)};
    std::printf(
        "global fields, %ld x %ld points, 16 bits, %ld messages a file; messages/s (best of 3) and the ratio "
        "to the full decode of the same file in this run\n",
        ni, nj, n_messages);
    std::printf("%-22s %9s | %9s %6s | %9s %6s | %9s %6s | %9s %6s\n", "packing", "full", "elements", "ratio", "floor",
                "ratio", "whole", "ratio", "MB/msg", "");
    for (const Case& c : cases) {
        const fs::path file = dir / (std::string("packing_") + c.packing + (c.bitmap ? "_bitmap" : "") + "_" +
                                     std::to_string(c.edition) + ".grib");
        if (!write_packed_file(file, c.edition, c.packing, c.bitmap, n_messages, ni, nj)) {
            std::printf("%-22s this ecCodes cannot write it\n", c.name);
            continue;
        }
        const std::vector<fs::path> files{file};
        long n = 0;
        const double t_full = best_of_3(
            [&] {
                long m = 0;
                (void)bdisp::bench::floor_loop(files, m);
                return m;
            },
            n);
        const double t_elem = best_of_3([&] { return element_loop(files, idx); }, n);
        bdisp::ingest::DecodeOptions whole;
        whole.headers_only = false;
        const bdisp::ingest::SiteDecoder floor_decoder(45.0, 9.0), whole_decoder(45.0, 9.0, whole);
        const double t_floor = best_of_3([&] { return floor_decoder.decode_file(file).n_messages; }, n);
        const double t_whole = best_of_3([&] { return whole_decoder.decode_file(file).n_messages; }, n);
        const double rate = static_cast<double>(n);
        std::printf("%-22s %9.0f | %9.0f %5.1fx | %9.0f %5.1fx | %9.0f %5.1fx | %9.2f\n", c.name, rate / t_full,
                    rate / t_elem, t_full / t_elem, rate / t_floor, t_full / t_floor, rate / t_whole, t_full / t_whole,
                    static_cast<double>(fs::file_size(file)) / rate / 1e6);
        if (!std::getenv("BDISP_BENCH_KEEP")) fs::remove(file);
    }
    std::fflush(stdout);
    if (n_files > 0)
        for (int edition : {2, 1}) {
            end_to_end(dir, edition, ni, nj, n_messages, n_files, idx);
            std::fflush(stdout);
        }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    int days = 9, threads = 2;
    long ni = 1440, nj = 721, n_messages = 24, n_files = 8;
    bool by_packing = false;
    fs::path dir = fs::temp_directory_path() / "bdisp_bench_ingest";
    for (int i = 1; i < argc; ++i)
        if (std::string(argv[i]) == "--packings") by_packing = true;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i];
        if (a == "--packings") {
            --i;  // a flag without a value
            continue;
        }
        if (a == "--ni")
            ni = std::atol(argv[i + 1]);
        else if (a == "--nj")
            nj = std::atol(argv[i + 1]);
        else if (a == "--messages")
            n_messages = std::atol(argv[i + 1]);
        else if (a == "--files")
            n_files = std::atol(argv[i + 1]);
        else if (a == "--days")
            days = std::atoi(argv[i + 1]);
        else if (a == "--dir")
            dir = argv[i + 1];
        else if (a == "--threads")
            threads = std::atoi(argv[i + 1]);
    }
    if (by_packing) return packings(dir, ni, nj, n_messages, n_files);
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
    double rss = 0.0, rss1 = 0.0, rss_inproc = 0.0;
    for (int rep = 0; rep < 2; ++rep) {
        t_floor = std::min(t_floor, bdisp::bench::floor_loop(files, n));
        t_ingest = std::min(t_ingest, ingest_run(dir, threads, rss));
        t_ingest1 = std::min(t_ingest1, ingest_run(dir, 1, rss1));
        t_inproc = std::min(t_inproc, ingest_run(dir, threads, rss_inproc, "--no-isolation"));
    }
    const double floor_rate = static_cast<double>(n) / t_floor;
    std::printf("archive: %zu files, %ld messages (bdisp synth --days %d)\n", files.size(), n, days);
    std::printf("floor (open + read values, 1 thread): %8.0f messages/s\n", floor_rate);
    std::printf("bdisp ingest --threads %d:             %8.0f messages/s  (%.2fx the floor), peak RSS %.0f MiB\n",
                threads, static_cast<double>(n) / t_ingest, t_floor / t_ingest, rss);
    std::printf("bdisp ingest --threads 1:             %8.0f messages/s  (%.2fx the floor), peak RSS %.0f MiB\n",
                static_cast<double>(n) / t_ingest1, t_floor / t_ingest1, rss1);
    // The cost of decoding in supervised worker processes (the default) against --no-isolation.
    std::printf("bdisp ingest --threads %d --no-isolation: %8.0f messages/s  (isolation costs %+.1f%%)\n", threads,
                static_cast<double>(n) / t_inproc, 100.0 * (t_ingest / t_inproc - 1.0));
    return 0;
}
