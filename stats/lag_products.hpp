#pragma once
// Sums of lag products s(l) = sum_{c=0}^{n-1-l} x_c x_{c+l} of a series on a uniform grid, directly
// (O(n L)) and through FFTW (O(n log n)): with the series zero-padded to m >= n + L points, the
// circular autocorrelation IFFT(|FFT(x)|^2) equals the linear one for lags 0..L (Wiener-Khinchin).

#include <fftw3.h>

#include <memory>
#include <span>
#include <vector>

namespace bdisp::stats {

/// s(l) for l = 0..n_lags-1 by the direct double sum. n_lags <= x.size().
std::vector<double> lag_products_direct(std::span<const double> x, int n_lags);

/// s(l) for l = 0..n_lags-1 through a real FFT of length m = the smallest 2^a 3^b 5^c >= n + n_lags.
/// Owns its FFTW plan (FFTW_ESTIMATE, so the plan and the result do not depend on timing).
/// Creating a plan is not thread-safe in FFTW: build one per thread, before starting threads.
class LagProductsFft {
public:
    LagProductsFft(int n, int n_lags);
    LagProductsFft(const LagProductsFft& other) : LagProductsFft(other.m_n, other.m_n_lags) {}
    LagProductsFft& operator=(const LagProductsFft& other);
    LagProductsFft(LagProductsFft&&) noexcept = default;
    LagProductsFft& operator=(LagProductsFft&&) noexcept = default;
    ~LagProductsFft() = default;

    int size() const noexcept { return m_n; }
    int n_lags() const noexcept { return m_n_lags; }
    int fft_length() const noexcept { return m_m; }

    /// Adds s(l) of x (size() values) to out[l], l = 0..n_lags()-1.
    void accumulate(std::span<const double> x, std::span<double> out);

private:
    // FFTW's planner and fftw_destroy_plan are not thread-safe (only fftw_execute is): both run
    // under one process-wide mutex, so accumulators may be built on several threads.
    struct PlanDelete {
        void operator()(fftw_plan_s* p) const noexcept;
    };
    struct FreeDelete {
        void operator()(void* p) const noexcept { fftw_free(p); }
    };
    int m_n = 0, m_n_lags = 0, m_m = 0;
    std::unique_ptr<double, FreeDelete> m_real;
    std::unique_ptr<fftw_complex, FreeDelete> m_spectrum;
    std::unique_ptr<fftw_plan_s, PlanDelete> m_forward, m_backward;
};

}  // namespace bdisp::stats
