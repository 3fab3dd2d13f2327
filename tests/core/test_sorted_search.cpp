#include "core/sorted_search.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

// upper_bound_from gives std::upper_bound's index from any guess (too low, too high, beyond the end),
// on even, uneven and repeated values, at, between and outside them; even_guess lands on it for
// evenly spaced values.
TEST(SortedSearch, UpperBoundFromAnyGuessIsStdUpperBound) {
    for (const std::vector<double>& v : std::vector<std::vector<double>>{
             {0.0, 50.0, 100.0, 150.0, 200.0}, {-3.0, -1.0, 0.5, 0.6, 7.0, 100.0}, {1.0, 2.0, 2.0, 2.0, 5.0}, {4.0}}) {
        std::vector<double> xs = v;
        for (int k = 0; k <= 400; ++k) xs.push_back(v.front() - 2.0 + (v.back() - v.front() + 4.0) * k / 400.0);
        for (const double x : xs) {
            const auto want = static_cast<std::size_t>(std::upper_bound(v.begin(), v.end(), x) - v.begin());
            for (std::size_t guess = 0; guess <= v.size() + 2; ++guess)
                EXPECT_EQ(bdisp::upper_bound_from(v, x, guess), want) << x << " from " << guess;
            EXPECT_EQ(bdisp::upper_bound_from(v, x, bdisp::even_guess(v.front(), v.back(), v.size(), x)), want) << x;
        }
    }
    const std::vector<double> even{0.0, 50.0, 100.0, 150.0, 200.0};
    for (const double x : {10.0, 50.0, 99.9, 150.0, 199.0})
        EXPECT_EQ(bdisp::even_guess(0.0, 200.0, even.size(), x),
                  static_cast<std::size_t>(std::upper_bound(even.begin(), even.end(), x) - even.begin()))
            << x;
}
