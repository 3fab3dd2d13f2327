#pragma once
// Peak resident memory of the benchmark process so far (getrusage), MiB. The peak only grows, so
// the benchmarks of one binary report it after each one, in the order they run.

#include <sys/resource.h>

namespace bdisp::bench {

inline double peak_rss_mib() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

}  // namespace bdisp::bench
