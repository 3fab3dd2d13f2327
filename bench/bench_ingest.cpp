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

// Wall seconds, CPU seconds and peak RSS (MiB) of `cmd` run by /bin/sh; exits when it fails.
struct Timed {
    double seconds = 0.0;
    double peak_rss_mib = 0.0;  ///< 0: not measured (no /usr/bin/time)
    double cpu_seconds = 0.0;   ///< user + system of the process and of its children (wait4)
};

// CPU seconds (user + system) of this process so far.
double cpu_now() {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

Timed run_timed(const std::string& cmd) {
    // The peak RSS from GNU time's wait4 (%M, KiB), not from ours: a forked child's peak counts the
    // pages of the process it was forked from until it execs (Linux keeps the high-water mark across
    // exec), so wait4 here would give this bench's own ~30 MiB for any smaller command.
    static const bool have_time = ::access("/usr/bin/time", X_OK) == 0;
    const std::string rss_file =
        (fs::temp_directory_path() / ("bench_ingest_rss_" + std::to_string(::getpid()))).string();
    std::string run = cmd;
    if (have_time) {
        run = "/usr/bin/time -f %M -o '" + rss_file + "' sh -c '";
        for (const char c : cmd) run += c == '\'' ? std::string("'\\''") : std::string(1, c);
        run += '\'';
    }
    const auto t0 = std::chrono::steady_clock::now();
    const pid_t pid = fork();
    if (pid == 0) {
        execl("/bin/sh", "sh", "-c", run.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    int status = 0;
    rusage usage{};
    if (pid < 0 || wait4(pid, &status, 0, &usage) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        std::fprintf(stderr, "bench_ingest: failed: %s\n", cmd.c_str());
        std::exit(1);
    }
    auto sec = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); };
    Timed out{seconds_since(t0), 0.0, sec(usage.ru_utime) + sec(usage.ru_stime)};
    if (have_time) {
        if (std::FILE* f = std::fopen(rss_file.c_str(), "r")) {
            long kib = 0;
            if (std::fscanf(f, "%ld", &kib) == 1) out.peak_rss_mib = static_cast<double>(kib) / 1024.0;
            std::fclose(f);
        }
        fs::remove(rss_file);
    }
    return out;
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

// Least-squares line t = a + b·n through the points (n, t); a in s, b in s per unit of n.
struct Line {
    double a = 0.0;
    double b = 0.0;
};
// Least squares through the origin, t = b·n: the in-process loops, whose one-time costs (ecCodes'
// definitions) the warm-up run has paid.
Line fit_origin(const std::vector<double>& n, const std::vector<double>& t) {
    double snn = 0, snt = 0;
    for (std::size_t i = 0; i < n.size(); ++i) {
        snn += n[i] * n[i];
        snt += n[i] * t[i];
    }
    return {0.0, snn > 0.0 ? snt / snn : 0.0};
}
Line fit_line(const std::vector<double>& n, const std::vector<double>& t) {
    const double k = static_cast<double>(n.size());
    double sn = 0, st = 0, snn = 0, snt = 0;
    for (std::size_t i = 0; i < n.size(); ++i) {
        sn += n[i];
        st += t[i];
        snn += n[i] * n[i];
        snt += n[i] * t[i];
    }
    const double d = k * snn - sn * sn;
    if (n.size() < 2 || d == 0.0) return {0.0, n.empty() || n[0] == 0.0 ? 0.0 : t[0] / n[0]};
    const double b = (k * snt - sn * st) / d;
    return {(st - b * sn) / k, b};
}

// One way of reading the archive timed at each size: wall and CPU seconds, peak RSS.
struct Method {
    const char* name;
    std::vector<Timed> at;  // one per size
};

// The whole of bdisp ingest and the tools a user has at hand, on the first n files (for each n of
// `sizes`, ascending) of max(sizes) global files of one simple packing (the site at 45 N 9 E, as the
// decode loops above); then each method's fixed and per-message cost (t = a + b·n over the sizes)
// and the archive size at which bdisp ingest reaches 10x the full decode.
void end_to_end(const fs::path& dir, int edition, long ni, long nj, long n_messages, const std::vector<long>& sizes,
                const int (&idx)[4]) {
    const long n_files = sizes.back();
    const fs::path folder = dir / fmt_name("e2e_grib", edition, "");
    fs::remove_all(folder);
    fs::create_directories(folder);
    std::vector<fs::path> files;
    for (long f = 0; f < n_files; ++f) {
        // Distinct dates: file f holds day f after 2024-01-01 (every date valid, across months).
        std::tm day{};
        day.tm_year = 124;
        day.tm_mday = 1 + static_cast<int>(f);
        day.tm_hour = 12;
        (void)timegm(&day);
        const long date = (day.tm_year + 1900) * 10000L + (day.tm_mon + 1) * 100L + day.tm_mday;
        files.push_back(folder / fmt_name("global_", f, ".grib"));
        if (!write_packed_file(files.back(), edition, "grid_simple", false, n_messages, ni, nj, date)) {
            std::printf("GRIB%d simple: this ecCodes cannot write it\n", edition);
            return;
        }
    }
    const bool have_cdo = std::system("command -v cdo >/dev/null 2>&1") == 0;
    Method full{"full decode loop (1 thread)", {}}, elem{"element access, 4 points", {}},
        ingest1{"bdisp ingest --threads 1", {}}, ingest2{"bdisp ingest --threads 2", {}},
        inproc{"bdisp ingest -t 1 --no-isolation", {}}, grib_get{"grib_get -l 45,9,4", {}},
        cdo{"cdo remapbil to the site (per file)", {}};
    std::vector<double> n_at;
    const fs::path db = dir / "e2e.sqlite";
    for (const long size : sizes) {
        const std::vector<fs::path> part(files.begin(), files.begin() + size);
        // bdisp ingest takes a folder: the first `size` files, linked into one.
        const fs::path subset = dir / fmt_name("e2e_subset", edition, "");
        fs::remove_all(subset);
        fs::create_directories(subset);
        for (const auto& f : part) fs::create_symlink(f, subset / f.filename());
        std::string all;
        for (const auto& f : part) {
            all += ' ';
            all += quoted(f);
        }
        long n = 0;
        (void)bdisp::bench::floor_loop(part, n);  // warm the page cache
        Timed t_full{1e300, 0.0, 1e300}, t_elem{1e300, 0.0, 1e300};
        for (int rep = 0; rep < 2; ++rep) {
            double c0 = cpu_now();
            t_full.seconds = std::min(t_full.seconds, bdisp::bench::floor_loop(part, n));
            t_full.cpu_seconds = std::min(t_full.cpu_seconds, cpu_now() - c0);
            c0 = cpu_now();
            const auto t0 = std::chrono::steady_clock::now();
            (void)element_loop(part, idx);
            t_elem.seconds = std::min(t_elem.seconds, seconds_since(t0));
            t_elem.cpu_seconds = std::min(t_elem.cpu_seconds, cpu_now() - c0);
        }
        full.at.push_back(t_full);
        elem.at.push_back(t_elem);
        auto ingest = [&](int threads, const char* extra) {
            Timed best{1e300, 0.0, 1e300};
            for (int rep = 0; rep < 2; ++rep) {
                for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(db.string() + suffix);
                const Timed t = run_timed("'" BDISP_BINARY "' ingest --no-progress --db " + quoted(db) +
                                          " --site bench --lat-deg 45 --lon-deg 9 --threads " +
                                          std::to_string(threads) + extra + " " + quoted(subset) + " 2>/dev/null");
                best.seconds = std::min(best.seconds, t.seconds);
                best.cpu_seconds = std::min(best.cpu_seconds, t.cpu_seconds);
                best.peak_rss_mib = std::max(best.peak_rss_mib, t.peak_rss_mib);
            }
            return best;
        };
        ingest1.at.push_back(ingest(1, ""));
        ingest2.at.push_back(ingest(2, ""));
        inproc.at.push_back(ingest(1, " --no-isolation"));
        grib_get.at.push_back(run_timed("grib_get -l 45,9,4" + all + " >/dev/null"));
        if (have_cdo) {
            std::string loop =
                "for f in" + all + "; do cdo -s -outputtab,value -remapbil,lon=9_lat=45 \"$f\" || exit 1; done";
            cdo.at.push_back(run_timed(loop + " >/dev/null"));
        }
        n_at.push_back(static_cast<double>(n));
        fs::remove_all(subset);

        const double rate = static_cast<double>(n);
        // Wall and CPU (user + system, the processes' own and their children's) against the full
        // decode's of this run: on a shared machine the CPU figure is the one to trust.
        auto row = [&](const Method& m) {
            const Timed& t = m.at.back();
            std::printf("  %-36s %9.0f  %7.2fx | %9.0f  %7.2fx  %7.2fx", m.name, rate / t.seconds,
                        t_full.seconds / t.seconds, rate / t.cpu_seconds, t_full.cpu_seconds / t.cpu_seconds,
                        t_elem.cpu_seconds / t.cpu_seconds);
            if (t.peak_rss_mib > 0) std::printf("  %6.0f MiB", t.peak_rss_mib);
            std::printf("\n");
        };
        double bytes = 0;
        for (const auto& f : part) bytes += static_cast<double>(fs::file_size(f));
        std::printf(
            "GRIB%d simple, end to end: %ld files, %ld messages, %.0f MB; messages/s and x the full decode by wall "
            "| by CPU, x the full decode and x element access, peak RSS\n",
            edition, size, n, bytes / 1e6);
        for (const Method* m : {&full, &elem, &ingest1, &ingest2, &inproc, &grib_get}) row(*m);
        if (have_cdo)
            row(cdo);
        else
            std::printf("  cdo: not installed (./run bench installs it)\n");
        std::fflush(stdout);
    }
    if (sizes.size() >= 2) {
        // t = a + b·n over the sizes (n messages): a the fixed cost of a run, b the cost of a message;
        // the two decode loops in this process through the origin (a = 0).
        std::printf(
            "GRIB%d simple, t = a + b*n over %zu sizes (%g..%g messages; the loops in this process a = 0): "
            "a ms, b us a message; CPU | wall\n",
            edition, sizes.size(), n_at.front(), n_at.back());
        auto line_of = [&](const Method& m, bool cpu) {
            std::vector<double> t;
            for (const Timed& x : m.at) t.push_back(cpu ? x.cpu_seconds : x.seconds);
            return &m == &full || &m == &elem ? fit_origin(n_at, t) : fit_line(n_at, t);
        };
        const Line full_cpu = line_of(full, true), full_wall = line_of(full, false);
        std::vector<const Method*> methods{&full, &elem, &ingest1, &ingest2, &inproc, &grib_get};
        if (have_cdo) methods.push_back(&cdo);
        for (const Method* m : methods) {
            const Line c = line_of(*m, true), w = line_of(*m, false);
            std::printf("  %-36s a %8.1f  b %8.1f  (x full as n grows: %7.1fx) | a %8.1f  b %8.1f  (%7.1fx)\n", m->name,
                        1e3 * c.a, 1e6 * c.b, full_cpu.b / c.b, 1e3 * w.a, 1e6 * w.b, full_wall.b / w.b);
        }
        // The archive size at which ingest on 1 thread reaches 10x the full decode: (a_f + b_f n) = 10 (a_i + b_i n).
        for (const bool cpu : {true, false}) {
            const Line f = cpu ? full_cpu : full_wall, i = line_of(ingest1, cpu);
            if (f.b > 10.0 * i.b)
                std::printf("  bdisp ingest --threads 1 reaches 10x the full decode by %s at n = %.0f messages\n",
                            cpu ? "CPU" : "wall", std::max(0.0, (10.0 * i.a - f.a) / (f.b - 10.0 * i.b)));
            else
                std::printf("  bdisp ingest --threads 1 never reaches 10x the full decode by %s (per message %.1fx)\n",
                            cpu ? "CPU" : "wall", f.b / i.b);
        }
    }
    if (!std::getenv("BDISP_BENCH_KEEP")) fs::remove_all(folder);
    for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(db.string() + suffix);
}

// The table of docs/ingest.md: each packing's full decode, element access and bdisp's site decode
// (byte floor and whole reading) on one file.
void packing_table(const fs::path& dir, long ni, long nj, long n_messages, const int (&idx)[4]) {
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
}

int packings(const fs::path& dir, long ni, long nj, long n_messages, const std::vector<long>& sizes, bool table) {
    fs::create_directories(dir);
    const int idx[4] = {static_cast<int>(ni * (nj / 4) + ni / 40), static_cast<int>(ni * (nj / 4) + ni / 40 + 1),
                        static_cast<int>(ni * (nj / 4 + 1) + ni / 40),
                        static_cast<int>(ni * (nj / 4 + 1) + ni / 40 + 1)};
    if (table) packing_table(dir, ni, nj, n_messages, idx);
    std::fflush(stdout);
    if (!sizes.empty() && sizes.back() > 0)
        for (int edition : {2, 1}) {
            end_to_end(dir, edition, ni, nj, n_messages, sizes, idx);
            std::fflush(stdout);
        }
    return 0;
}

// "8,40,100" -> {8, 40, 100} (sorted; --files): the archive sizes of the end-to-end runs.
std::vector<long> parse_sizes(const std::string& text) {
    std::vector<long> out;
    std::size_t at = 0;
    while (at <= text.size()) {
        const std::size_t comma = std::min(text.find(',', at), text.size());
        const long n = std::atol(text.substr(at, comma - at).c_str());
        if (n > 0) out.push_back(n);
        at = comma + 1;
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
}

}  // namespace

int main(int argc, char** argv) {
    int days = 9, threads = 2;
    long ni = 1440, nj = 721, n_messages = 24;
    std::vector<long> sizes{8};  // --files: the archive sizes of the end-to-end runs, in files
    bool by_packing = false, table = true;
    fs::path dir = fs::temp_directory_path() / "bdisp_bench_ingest";
    for (int i = 1; i < argc; ++i)
        if (std::string(argv[i]) == "--packings")
            by_packing = true;
        else if (std::string(argv[i]) == "--end-to-end")
            by_packing = true, table = false;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i];
        if (a == "--packings" || a == "--end-to-end") {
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
            sizes = parse_sizes(argv[i + 1]);
        else if (a == "--days")
            days = std::atoi(argv[i + 1]);
        else if (a == "--dir")
            dir = argv[i + 1];
        else if (a == "--threads")
            threads = std::atoi(argv[i + 1]);
    }
    if (by_packing) return packings(dir, ni, nj, n_messages, sizes, table);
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
