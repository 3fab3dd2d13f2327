#pragma once
// std::upper_bound on a sorted array from a guess: the same index, found by a walk from where the
// caller expects it (evenly spaced samples: exactly there), instead of a binary search whose
// branches the processor cannot predict. For the hot lookups of the simulator's right-hand side.

#include <cstddef>
#include <span>

namespace bdisp {

/// The index of the first element of `sorted` (non-decreasing) greater than x, as std::upper_bound
/// gives it, walking from `guess` (any value: clamped to [0, size]). O(distance from the guess).
/// x must not be NaN.
inline std::size_t upper_bound_from(std::span<const double> sorted, double x, std::size_t guess) noexcept {
    std::size_t j = guess < sorted.size() ? guess : sorted.size();
    while (j > 0 && sorted[j - 1] > x) --j;
    while (j < sorted.size() && sorted[j] <= x) ++j;
    return j;
}

/// The guess for evenly spaced samples from `front` to `back` (n of them): where x would be.
inline std::size_t even_guess(double front, double back, std::size_t n, double x) noexcept {
    if (!(x > front) || !(back > front) || n < 2) return 0;
    const double k = (x - front) / (back - front) * static_cast<double>(n - 1);
    return k < static_cast<double>(n) ? static_cast<std::size_t>(k) + 1 : n;
}

}  // namespace bdisp
