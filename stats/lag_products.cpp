#include "stats/lag_products.hpp"

#include "core/error.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <mutex>

namespace bdisp::stats {

std::vector<double> lag_products_direct(std::span<const double> x, int n_lags) {
    const auto n = static_cast<int>(x.size());
    if (n_lags < 1 || n_lags > n)
        throw DataError(fmt::format("lag products need 1 <= lags <= {} points, got {} lags", n, n_lags));
    std::vector<double> s(static_cast<std::size_t>(n_lags), 0.0);
    for (int l = 0; l < n_lags; ++l) {
        double acc = 0.0;
        for (int c = 0; c + l < n; ++c) acc += x[static_cast<std::size_t>(c)] * x[static_cast<std::size_t>(c + l)];
        s[static_cast<std::size_t>(l)] = acc;
    }
    return s;
}

namespace {

int smooth_length(int at_least) {
    for (int m = at_least;; ++m) {
        int r = m;
        for (int f : {2, 3, 5})
            while (r % f == 0) r /= f;
        if (r == 1) return m;
    }
}

std::mutex& planner_mutex() {
    static std::mutex m;
    return m;
}

}  // namespace

void LagProductsFft::PlanDelete::operator()(fftw_plan_s* p) const noexcept {
    std::lock_guard lock(planner_mutex());
    fftw_destroy_plan(p);
}

LagProductsFft::LagProductsFft(int n, int n_lags) : m_n(n), m_n_lags(n_lags) {
    if (n < 1 || n_lags < 1 || n_lags > n)
        throw DataError(fmt::format("FFT lag products need 1 <= lags <= {} points, got {} lags", n, n_lags));
    m_m = smooth_length(n + n_lags);
    const auto m = static_cast<std::size_t>(m_m);
    m_real.reset(fftw_alloc_real(m));
    m_spectrum.reset(fftw_alloc_complex(m / 2 + 1));
    if (!m_real || !m_spectrum) throw Error(fmt::format("FFTW could not allocate buffers of {} points", m_m));
    {
        std::lock_guard lock(planner_mutex());
        m_forward.reset(fftw_plan_dft_r2c_1d(m_m, m_real.get(), m_spectrum.get(), FFTW_ESTIMATE));
        m_backward.reset(fftw_plan_dft_c2r_1d(m_m, m_spectrum.get(), m_real.get(), FFTW_ESTIMATE));
    }
    if (!m_forward || !m_backward) throw Error(fmt::format("FFTW could not plan a real FFT of {} points", m_m));
}

LagProductsFft& LagProductsFft::operator=(const LagProductsFft& other) {
    if (this != &other) *this = LagProductsFft(other.m_n, other.m_n_lags);
    return *this;
}

void LagProductsFft::accumulate(std::span<const double> x, std::span<double> out) {
    if (static_cast<int>(x.size()) != m_n || static_cast<int>(out.size()) < m_n_lags)
        throw DataError(fmt::format("FFT lag products planned for {} points and {} lags, got {} points and {} outputs",
                                    m_n, m_n_lags, x.size(), out.size()));
    double* r = m_real.get();
    std::copy(x.begin(), x.end(), r);
    std::fill(r + m_n, r + m_m, 0.0);
    fftw_execute(m_forward.get());
    fftw_complex* s = m_spectrum.get();
    for (int k = 0; k <= m_m / 2; ++k) {
        s[k][0] = s[k][0] * s[k][0] + s[k][1] * s[k][1];
        s[k][1] = 0.0;
    }
    fftw_execute(m_backward.get());  // unnormalised: m times the circular autocorrelation
    const double scale = 1.0 / m_m;
    for (int l = 0; l < m_n_lags; ++l) out[static_cast<std::size_t>(l)] += r[l] * scale;
}

}  // namespace bdisp::stats
