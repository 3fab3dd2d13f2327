#pragma once
// glibc malloc settings for bdisp's processes. ecCodes allocates (calloc) and frees a few hundred
// kB for every message handle; with glibc's defaults the top of the heap is trimmed back to the
// kernel after each free (M_TRIM_THRESHOLD 128 kB) and large blocks are mmap'ed, so every message
// pays brk, page faults and zeroing again: perf on `bdisp predict --forecast` (550-message IFS
// file) put 25 % of the samples in brk/munmap/page faults, and the CPU time went from 0.64 s to
// 0.34 s with these settings (docs/benchmarks.md). Freed memory is kept for reuse instead; the
// peak resident size is unchanged there (31 MB).

#include <malloc.h>

namespace bdisp {

/// Call once at the start of a process (main, a benchmark); harmless if called again.
inline void tune_allocator() noexcept {
    mallopt(M_TRIM_THRESHOLD, 256 << 20);  // return memory to the kernel only above 256 MiB free at the top
    mallopt(M_TOP_PAD, 16 << 20);          // grow the heap 16 MiB at a time
    mallopt(M_MMAP_THRESHOLD, 32 << 20);   // blocks below 32 MiB come from the heap, not mmap
}

}  // namespace bdisp
