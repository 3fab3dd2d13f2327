#include "model/lincov.hpp"

#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "core/random.hpp"
#include "model/ascent_rates.hpp"
#include "model/dual.hpp"
#include "model/gas_mass_mixture.hpp"
#include "model/monte_carlo.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <type_traits>

namespace bdisp::model {
namespace lincov {

namespace {

// a b for the small matrices of LinCov (13 x 13 and less): the coefficient-based product, without
// the blocking and packing of Eigen's general product (which it needs only for large matrices).
template <class A, class B>
auto mul(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) {
    return a.lazyProduct(b).eval();
}

// exp(m) by scaling and squaring with the [7/7] Pade approximant, for a dynamic or fixed-size
// square matrix. N(x) = sum_k c_k x^k, D(x) = N(-x), c_0 = 1, c_k = c_{k-1} (q - k + 1) / (k (2q - k + 1)),
// evaluated as Higham (2005) does: with x2 = x^2, x4, x6, N = V + U and D = V - U, where
// V = c6 x6 + c4 x4 + c2 x2 + c0 I and U = x (c7 x6 + c5 x4 + c3 x2 + c1 I): four products.
template <class M>
M pade_exponential(const M& m) {
    constexpr int q = 7;
    constexpr double theta = 0.95;  // Higham (2005), Table 2.3, m = 7
    const double norm = m.cwiseAbs().colwise().sum().maxCoeff();
    int squarings = 0;
    if (norm > theta) squarings = static_cast<int>(std::ceil(std::log2(norm / theta)));
    const M x = m / std::ldexp(1.0, squarings);
    std::array<double, q + 1> c{};
    c[0] = 1.0;
    for (int k = 1; k <= q; ++k)
        c[static_cast<std::size_t>(k)] = c[static_cast<std::size_t>(k - 1)] * static_cast<double>(q - k + 1) /
                                         static_cast<double>(k * (2 * q - k + 1));
    const Eigen::Index n = m.rows();
    const M id = M::Identity(n, n);
    const M x2 = mul(x, x), x4 = mul(x2, x2), x6 = mul(x4, x2);
    const M u = mul(x, M(c[7] * x6 + c[5] * x4 + c[3] * x2 + c[1] * id));
    const M v = c[6] * x6 + c[4] * x4 + c[2] * x2 + c[0] * id;
    M r = M(v - u).partialPivLu().solve(M(v + u));
    for (int i = 0; i < squarings; ++i) r = mul(r, r);
    return r;
}

}  // namespace

Eigen::MatrixXd matrix_exponential(const Eigen::MatrixXd& m) { return pade_exponential(m); }

namespace {

// The augmented state's structure (docs/dispersion.md, "The discrete propagation"): x, the 7 physical
// states, then a, the 6 error states (4 Gauss-Markov, 2 constant at the launch site), whose rows of A
// are zero but for the Gauss-Markov decay on the diagonal: A = [[A_xx, A_xa], [0, diag(l)]]. Sums and
// products of such matrices, the Pade approximant's solve and exp(A) keep that form, so a product costs
// 7 x 7 x (7 + 6) multiplications instead of 13^3, and Phi P Phi^T of a symmetric P three blocks.
constexpr int n_x = static_cast<int>(physical::count), n_a = static_cast<int>(count) - n_x;
struct Triangular {
    Eigen::Matrix<double, n_x, n_x> xx;
    Eigen::Matrix<double, n_x, n_a> xa;
    Eigen::Matrix<double, n_a, 1> d;

    static Triangular identity() {
        return {Eigen::Matrix<double, n_x, n_x>::Identity(), Eigen::Matrix<double, n_x, n_a>::Zero(),
                Eigen::Matrix<double, n_a, 1>::Ones()};
    }
    // The structure of m, or nullopt when m has a non-zero below the diagonal of its error block.
    static std::optional<Triangular> of(const Matrix& m) {
        const auto low = m.bottomRows<n_a>();
        for (int i = 0; i < n_a; ++i)
            for (int j = 0; j < static_cast<int>(count); ++j)
                if (j != n_x + i && low(i, j) != 0.0) return std::nullopt;
        return Triangular{m.topLeftCorner<n_x, n_x>(), m.topRightCorner<n_x, n_a>(),
                          m.bottomRightCorner<n_a, n_a>().diagonal()};
    }
    Matrix full() const {
        Matrix m = Matrix::Zero();
        m.topLeftCorner<n_x, n_x>() = xx;
        m.topRightCorner<n_x, n_a>() = xa;
        m.bottomRightCorner<n_a, n_a>().diagonal() = d;
        return m;
    }
    Triangular operator*(const Triangular& b) const {
        return {xx.lazyProduct(b.xx), xx.lazyProduct(b.xa) + xa * b.d.asDiagonal(), d.cwiseProduct(b.d)};
    }
    Triangular operator+(const Triangular& b) const { return {xx + b.xx, xa + b.xa, d + b.d}; }
    Triangular operator-(const Triangular& b) const { return {xx - b.xx, xa - b.xa, d - b.d}; }
    Triangular operator*(double c) const { return {c * xx, c * xa, c * d}; }
    double norm1() const {  // the largest column sum of |m|
        double n = xx.cwiseAbs().colwise().sum().maxCoeff();
        for (int j = 0; j < n_a; ++j) n = std::max(n, xa.col(j).cwiseAbs().sum() + std::abs(d(j)));
        return n;
    }
    // this^-1 b: the error block is diagonal, the physical one by LU with partial pivoting, written out on
    // row-major copies (Eigen's PartialPivLU and its blocked triangular solve pack their operands, which for
    // 7 x 7 costs more than the arithmetic): the same operations in the same order as Eigen's unblocked LU
    // (the first largest pivot, the rows swapped whole, the column divided by the pivot, the rank-one update)
    // and the substitutions on [b_xx, b_xa - m_xa diag(r_d)] together, each row operation contiguous.
    Triangular solve(const Triangular& b) const {
        Triangular r;
        r.d = b.d.cwiseQuotient(d);
        using Rows = Eigen::Matrix<double, n_x, n_x + n_a, Eigen::RowMajor>;
        Eigen::Matrix<double, n_x, n_x, Eigen::RowMajor> f = xx;
        Rows x;
        x.leftCols<n_x>() = b.xx;
        x.rightCols<n_a>() = b.xa - xa * r.d.asDiagonal();
        for (int k = 0; k < n_x; ++k) {
            int pivot = k;
            double biggest = std::abs(f(k, k));
            for (int i = k + 1; i < n_x; ++i)
                if (std::abs(f(i, k)) > biggest) {
                    biggest = std::abs(f(i, k));
                    pivot = i;
                }
            if (biggest != 0.0) {
                if (pivot != k) {
                    f.row(k).swap(f.row(pivot));
                    x.row(k).swap(x.row(pivot));
                }
                for (int i = k + 1; i < n_x; ++i) f(i, k) /= f(k, k);
            }
            for (int i = k + 1; i < n_x; ++i)
                for (int j = k + 1; j < n_x; ++j) f(i, j) -= f(i, k) * f(k, j);
        }
        for (int i = 1; i < n_x; ++i)  // L, unit lower
            for (int j = 0; j < i; ++j) x.row(i) -= f(i, j) * x.row(j);
        for (int i = n_x - 1; i >= 0; --i) {  // U
            for (int j = i + 1; j < n_x; ++j) x.row(i) -= f(i, j) * x.row(j);
            x.row(i) /= f(i, i);
        }
        r.xx = x.leftCols<n_x>();
        r.xa = x.rightCols<n_a>();
        return r;
    }
    // this p this^T for a symmetric p.
    Matrix congruence(const Matrix& p) const {
        const auto pxx = p.topLeftCorner<n_x, n_x>();
        const auto pxa = p.topRightCorner<n_x, n_a>();
        const auto paa = p.bottomRightCorner<n_a, n_a>();
        const Eigen::Matrix<double, n_x, n_x> m1 = xx.lazyProduct(pxx) + xa.lazyProduct(pxa.transpose());
        const Eigen::Matrix<double, n_x, n_a> m2 = xx.lazyProduct(pxa) + xa.lazyProduct(paa);
        Matrix out;
        out.topLeftCorner<n_x, n_x>() = m1.lazyProduct(xx.transpose()) + m2.lazyProduct(xa.transpose());
        out.topRightCorner<n_x, n_a>() = m2 * d.asDiagonal();
        out.bottomLeftCorner<n_a, n_x>() = out.topRightCorner<n_x, n_a>().transpose();
        out.bottomRightCorner<n_a, n_a>() = d.asDiagonal() * paa * d.asDiagonal();
        return out;
    }
    Eigen::Matrix<double, count, 1> apply(const Eigen::Matrix<double, count, 1>& v) const {
        Eigen::Matrix<double, count, 1> r;
        r.head<n_x>() = xx * v.head<n_x>() + xa * v.tail<n_a>();
        r.tail<n_a>() = d.cwiseProduct(v.tail<n_a>());
        return r;
    }
};

// exp(m) of the structured matrix by the same [7/7] Pade approximant and scaling as pade_exponential.
Triangular pade_exponential(const Triangular& m) {
    constexpr int q = 7;
    constexpr double theta = 0.95;
    const double norm = m.norm1();
    int squarings = 0;
    if (norm > theta) squarings = static_cast<int>(std::ceil(std::log2(norm / theta)));
    const Triangular x = m * (1.0 / std::ldexp(1.0, squarings));
    std::array<double, q + 1> c{};
    c[0] = 1.0;
    for (int k = 1; k <= q; ++k)
        c[static_cast<std::size_t>(k)] = c[static_cast<std::size_t>(k - 1)] * static_cast<double>(q - k + 1) /
                                         static_cast<double>(k * (2 * q - k + 1));
    const Triangular id = Triangular::identity();
    const Triangular x2 = x * x, x4 = x2 * x2, x6 = x4 * x2;
    const Triangular u = x * (x6 * c[7] + x4 * c[5] + x2 * c[3] + id * c[1]);
    const Triangular v = x6 * c[6] + x4 * c[4] + x2 * c[2] + id * c[0];
    Triangular r = (v - u).solve(v + u);
    for (int i = 0; i < squarings; ++i) r = r * r;
    return r;
}

// a b for the small fixed-size matrices of the block propagation, each column of the product a sum of a's
// columns held in registers: for 7-row matrices about twice as fast as the coefficient-based lazyProduct
// (the same sums, in the same order).
template <class A, class B>
Eigen::Matrix<double, A::RowsAtCompileTime, B::ColsAtCompileTime> small_product(const Eigen::MatrixBase<A>& a,
                                                                                const Eigen::MatrixBase<B>& b) {
    Eigen::Matrix<double, A::RowsAtCompileTime, B::ColsAtCompileTime> c;
    for (Eigen::Index j = 0; j < b.cols(); ++j) {
        Eigen::Matrix<double, A::RowsAtCompileTime, 1> s = a.col(0) * b(0, j);
        for (Eigen::Index k = 1; k < a.cols(); ++k) s += a.col(k) * b(k, j);
        c.col(j) = s;
    }
    return c;
}

// a b of two structured matrices (Triangular::operator*, with small_product).
Triangular times(const Triangular& a, const Triangular& b) {
    return {small_product(a.xx, b.xx), small_product(a.xx, b.xa) + a.xa * b.d.asDiagonal(), a.d.cwiseProduct(b.d)};
}

// y += c x and y += c I, in place.
void add_scaled(Triangular& y, double c, const Triangular& x) {
    y.xx += c * x.xx;
    y.xa += c * x.xa;
    y.d += c * x.d;
}
void add_identity(Triangular& y, double c) {
    y.xx.diagonal().array() += c;
    y.d.array() += c;
}

// The [q/q] Pade approximant of exp(x) for q in {3, 5, 7, 9}, evaluated as pade_exponential does (N = V + U,
// D = V - U, U the odd and V the even terms; the even powers x^2, x^4, ... one product each).
Triangular pade_approximant(const Triangular& x, int q) {
    std::array<double, 10> c{};
    c[0] = 1.0;
    for (int k = 1; k <= q; ++k)
        c[static_cast<std::size_t>(k)] = c[static_cast<std::size_t>(k - 1)] * static_cast<double>(q - k + 1) /
                                         static_cast<double>(k * (2 * q - k + 1));
    const Triangular x2 = times(x, x);
    Triangular power = x2, odd = x2 * c[3], v = x2 * c[2];
    add_identity(odd, c[1]);
    add_identity(v, c[0]);
    for (int k = 2; 2 * k <= q; ++k) {
        power = times(power, x2);
        add_scaled(odd, c[static_cast<std::size_t>(2 * k + 1)], power);
        add_scaled(v, c[static_cast<std::size_t>(2 * k)], power);
    }
    const Triangular u = times(x, odd);
    Triangular num = v, den = v;
    add_scaled(num, 1.0, u);
    add_scaled(den, -1.0, u);
    return den.solve(num);
}

// exp(m) for the block propagation: the matrix exponential of pade_exponential, in fewer products.
// - A diagonal similarity B = D^-1 m D by powers of two (exact in floating point; exp(m) = D exp(B) D^-1):
//   two sweeps of Osborne's iteration on the physical block (as LAPACK's dgebal), which brings the
//   altitude's dz/dt = Vz (1 m per m/s, 5 of the 1-norm's 5.6 at dt/2 = 5 s) down to the size of the
//   rest; an error column, whose row is zero but the diagonal, is only scaled down to the physical
//   block's norm (smaller would cost its own relative accuracy).
// - The [q/q] Pade approximant of the lowest q in {3, 5, 7, 9} whose bound holds for |B|_1 (Higham
//   2005, Table 2.3: backward error below the unit roundoff), scaling and squaring beyond theta_9.
Triangular balanced_exponential(const Triangular& m) {
    Triangular b = m;
    Eigen::Matrix<double, n_x, 1> scale = Eigen::Matrix<double, n_x, 1>::Ones();
    for (int sweep = 0; sweep < 2; ++sweep)
        for (int i = 0; i < n_x; ++i) {
            double c = 0.0, r = b.xa.row(i).cwiseAbs().sum();
            for (int k = 0; k < n_x; ++k)
                if (k != i) {
                    c += std::abs(b.xx(k, i));
                    r += std::abs(b.xx(i, k));
                }
            if (!(c > 0.0) || !(r > 0.0) || !std::isfinite(c + r)) continue;
            const double s = c + r;
            double f = 1.0, g = r / 2.0;
            while (c < g) {
                f *= 2.0;
                c *= 2.0;
                r /= 2.0;
                g /= 2.0;
            }
            g = c / 2.0;
            while (g >= r) {
                f /= 2.0;
                c /= 2.0;
                g /= 2.0;
                r *= 2.0;
            }
            if (c + r >= 0.95 * s) continue;
            scale(i) *= f;
            b.xx.col(i) *= f;
            b.xx.row(i) /= f;
            b.xa.row(i) /= f;
        }
    const double norm_xx = b.xx.cwiseAbs().colwise().sum().maxCoeff();
    Eigen::Matrix<double, n_a, 1> scale_a = Eigen::Matrix<double, n_a, 1>::Ones();
    for (int j = 0; j < n_a; ++j) {
        double col = b.xa.col(j).cwiseAbs().sum();
        if (!std::isfinite(col)) continue;
        while (col > norm_xx && col > std::abs(b.d(j))) {
            scale_a(j) /= 2.0;
            col /= 2.0;
        }
        b.xa.col(j) *= scale_a(j);
    }
    // Higham (2005), Table 2.3.
    constexpr std::array<std::pair<int, double>, 4> orders{
        {{3, 1.495585217958292e-2}, {5, 2.539398330063230e-1}, {7, 9.504178996162932e-1}, {9, 2.097847961257068}}};
    const double norm = b.norm1();
    int q = 9, squarings = 0;
    for (const auto& [order, theta] : orders)
        if (norm <= theta) {
            q = order;
            break;
        }
    if (norm > orders.back().second) squarings = static_cast<int>(std::ceil(std::log2(norm / orders.back().second)));
    Triangular r = pade_approximant(b * (1.0 / std::ldexp(1.0, squarings)), q);
    for (int i = 0; i < squarings; ++i) r = times(r, r);
    // D exp(B) D^-1.
    for (int i = 0; i < n_x; ++i) {
        r.xx.row(i) *= scale(i);
        r.xa.row(i) *= scale(i);
        r.xx.col(i) /= scale(i);
    }
    for (int j = 0; j < n_a; ++j) r.xa.col(j) /= scale_a(j);
    return r;
}

// One covariance step on the structure (LinCovPropagation::blocks): E = exp(A dt/2), Phi = E^2 with the
// Gauss-Markov diagonal exactly exp(-|dz|/Z), the rates a_i = |dz|/(Z_i dt) (as StepTransition).
struct BlockStep {
    Triangular half, phi;
    std::array<double, n_gm> rate{};
    double dt_s = 0.0;
};

BlockStep block_step(const Matrix& a_mid, const std::array<double, n_gm>& length_m, double dz_m, double dt_s) {
    if (!(dt_s > 0.0)) throw DataError(fmt::format("LinCov step: dt must be > 0 s, got {}", dt_s));
    // The error states' rows of A are zero but the Gauss-Markov diagonal (LinCovPlan checks the Jacobians).
    Triangular a{a_mid.topLeftCorner<n_x, n_x>(), a_mid.topRightCorner<n_x, n_a>(),
                 Eigen::Matrix<double, n_a, 1>::Zero()};
    BlockStep st;
    st.dt_s = dt_s;
    for (std::size_t i = 0; i < n_gm; ++i) {
        st.rate[i] = std::isinf(length_m[i]) ? 0.0 : std::abs(dz_m) / (length_m[i] * dt_s);
        a.d(static_cast<Eigen::Index>(i)) = -st.rate[i];
    }
    st.half = balanced_exponential(a * (0.5 * dt_s));
    st.phi = times(st.half, st.half);
    for (std::size_t i = 0; i < n_gm; ++i) st.phi.d(static_cast<Eigen::Index>(i)) = std::exp(-st.rate[i] * dt_s);
    return st;
}

// One source's covariance on its own states (LinCovPropagation::blocks): the 7 physical states and the K
// error states it drives, of which the first G are Gauss-Markov (`error`: indices into the 6 error states
// du, dv, dT, dp, dT_s, dp_s). The other error states of that source's covariance are zero at the start
// and stay zero (their rows of A are zero but the diagonal, and the source's noise does not drive them),
// so this is the 13-state covariance without its zero rows and columns.
template <int K, int G>
class SourceBlocks {
public:
    using Cols = Eigen::Matrix<double, n_x, K>;

    SourceBlocks(const Matrix& p0, const std::array<Eigen::Index, K>& error, const Eigen::Matrix4d& stationary)
        : m_error(error) {
        m_xx = p0.topLeftCorner<n_x, n_x>();
        for (int k = 0; k < K; ++k) {
            m_xe.col(k) = p0.col(n_x + error[static_cast<std::size_t>(k)]).template head<n_x>();
            for (int l = 0; l < K; ++l)
                m_ee(k, l) = p0(n_x + error[static_cast<std::size_t>(k)], n_x + error[static_cast<std::size_t>(l)]);
        }
        for (int k = 0; k < G; ++k)
            for (int l = 0; l < G; ++l)
                m_s(k, l) = stationary(error[static_cast<std::size_t>(k)], error[static_cast<std::size_t>(l)]);
        m_noisy = !m_s.isZero();
    }

    // P <- Phi P Phi^T + Q_d (Triangular::congruence and StepTransition::noise on these states).
    void step(const BlockStep& st) {
        const Cols g = gather(st.phi.xa);
        const Eigen::Matrix<double, K, 1> d = gather_d(st.phi.d);
        const Cols y = small_product(st.phi.xx, m_xe);
        const Cols w = y + small_product(g, m_ee);
        const Eigen::Matrix<double, n_x, n_x> fp = small_product(st.phi.xx, m_xx);
        m_xx = small_product(fp, st.phi.xx.transpose()) + small_product(w, g.transpose()) +
               small_product(g, y.transpose());
        m_xe = w * d.asDiagonal();
        m_ee = d.asDiagonal() * m_ee * d.asDiagonal();
        if (!m_noisy) return;
        // Q_d = dt/6 (W + 4 E W E^T + Phi W Phi^T) on the Gauss-Markov columns; their own block exact.
        Eigen::Matrix<double, G, G> wn;
        for (int k = 0; k < G; ++k)
            for (int l = 0; l < G; ++l)
                wn(k, l) = m_s(k, l) * (st.rate[static_cast<std::size_t>(m_error[static_cast<std::size_t>(k)])] +
                                        st.rate[static_cast<std::size_t>(m_error[static_cast<std::size_t>(l)])]);
        const Eigen::Matrix<double, n_x, G> eg = gather(st.half.xa).template leftCols<G>(),
                                            pg = g.template leftCols<G>();
        const Eigen::Matrix<double, K, 1> ed = gather_d(st.half.d);
        const Eigen::Matrix<double, n_x, G> ew = eg.lazyProduct(wn), pw = pg.lazyProduct(wn);
        const double h = st.dt_s / 6.0;
        m_xx += h * (4.0 * ew.lazyProduct(eg.transpose()) + pw.lazyProduct(pg.transpose()));
        for (int k = 0; k < G; ++k) {
            m_xe.col(k) += h * (4.0 * ed(k) * ew.col(k) + d(k) * pw.col(k));
            for (int l = 0; l < G; ++l) m_ee(k, l) += m_s(k, l) * (1.0 - d(k) * d(l));
        }
    }

    // S P S^T for S = I + u v^T with u on the physical states (lincov::saltate on these states).
    void saltate(const Eigen::Matrix<double, count, 1>& u, const Eigen::Matrix<double, count, 1>& v) {
        const auto ux = u.head<n_x>();
        const auto vx = v.head<n_x>();
        Eigen::Matrix<double, K, 1> ve;
        for (int k = 0; k < K; ++k) ve(k) = v(n_x + m_error[static_cast<std::size_t>(k)]);
        const Eigen::Matrix<double, n_x, 1> px = m_xx * vx + m_xe * ve;
        const Eigen::Matrix<double, K, 1> pe = m_xe.transpose() * vx + m_ee * ve;
        const double c = vx.dot(px) + ve.dot(pe);
        m_xx += ux * px.transpose() + px * ux.transpose() + c * (ux * ux.transpose());
        m_xe += ux * pe.transpose();
    }

    // J P J^T for the position map J, which is zero on the error states.
    Eigen::Matrix2d position(const Eigen::Matrix<double, 2, n_x>& jx) const {
        return jx.lazyProduct(m_xx).lazyProduct(jx.transpose());
    }
    // J P e_k for the source's error state k, and the error states' own block.
    Eigen::Vector2d position_cross(const Eigen::Matrix<double, 2, n_x>& jx, int k) const { return jx * m_xe.col(k); }
    const Eigen::Matrix<double, K, K>& errors() const noexcept { return m_ee; }

private:
    template <class M>
    Cols gather(const M& xa) const {
        Cols c;
        for (int k = 0; k < K; ++k) c.col(k) = xa.col(m_error[static_cast<std::size_t>(k)]);
        return c;
    }
    Eigen::Matrix<double, K, 1> gather_d(const Eigen::Matrix<double, n_a, 1>& d) const {
        Eigen::Matrix<double, K, 1> r;
        for (int k = 0; k < K; ++k) r(k) = d(m_error[static_cast<std::size_t>(k)]);
        return r;
    }

    std::array<Eigen::Index, K> m_error;
    Eigen::Matrix<double, n_x, n_x> m_xx;
    Cols m_xe;
    Eigen::Matrix<double, K, K> m_ee;
    Eigen::Matrix<double, G, G> m_s;
    bool m_noisy = false;
};

// One step's transition: Phi = E^2 with E = exp(A dt/2); the noise of any stationary covariance
// S of the Gauss-Markov states from the same E (Q_d is linear in W). M: the matrix type (13 x 13
// fixed in LinCovPlan, dynamic in discrete_step), G: the number of Gauss-Markov states (or Dynamic).
template <class M, int G>
class StepTransition {
public:
    using Columns = Eigen::Matrix<double, M::RowsAtCompileTime, G>;
    using Small = Eigen::Matrix<double, G, G>;

    StepTransition(M a, const std::vector<std::size_t>& gm, const std::vector<double>& length_m, double ds_m,
                   double dt_s)
        : m_gm(gm), m_dt_s(dt_s) {
        if (!(dt_s > 0.0)) throw DataError(fmt::format("LinCov step: dt must be > 0 s, got {}", dt_s));
        if (gm.size() != length_m.size()) throw DataError("LinCov step: one length per Gauss-Markov state");
        const double ds = std::abs(ds_m);
        for (std::size_t i = 0; i < gm.size(); ++i) {
            // de/dt = -(|dz/dt|/Z) e: the climb's mean rate over the step, so that exp(-a dt) = exp(-|dz|/Z).
            const double rate = std::isinf(length_m[i]) ? 0.0 : ds / (length_m[i] * dt_s);
            m_rate.push_back(rate);
            m_phi_gm.push_back(std::exp(-rate * dt_s));
            a.row(static_cast<Eigen::Index>(gm[i])).setZero();
            a(static_cast<Eigen::Index>(gm[i]), static_cast<Eigen::Index>(gm[i])) = -rate;
        }
        M half;
        if constexpr (std::is_same_v<M, Matrix>) m_triangular = Triangular::of(a);
        if (m_triangular) {
            // The same algebra on the structure (Triangular); the Gauss-Markov block of Phi exact.
            const Triangular e = pade_exponential(*m_triangular * (0.5 * dt_s));
            *m_triangular = e * e;
            for (std::size_t i = 0; i < gm.size(); ++i)
                m_triangular->d(static_cast<Eigen::Index>(gm[i]) - n_x) = m_phi_gm[i];
            half = e.full();
            m_phi = m_triangular->full();
        } else {
            half = pade_exponential(M(a * (0.5 * dt_s)));
            m_phi = mul(half, half);
            for (std::size_t i = 0; i < gm.size(); ++i) {
                const auto g = static_cast<Eigen::Index>(gm[i]);
                m_phi.row(g).setZero();
                m_phi(g, g) = m_phi_gm[i];
            }
        }
        // Only the Gauss-Markov columns of E and Phi meet W.
        const auto n = m_phi.rows();
        const auto m = static_cast<Eigen::Index>(gm.size());
        m_e_cols.resize(n, m);
        m_p_cols.resize(n, m);
        for (Eigen::Index i = 0; i < m; ++i) {
            m_e_cols.col(i) = half.col(static_cast<Eigen::Index>(gm[static_cast<std::size_t>(i)]));
            m_p_cols.col(i) = m_phi.col(static_cast<Eigen::Index>(gm[static_cast<std::size_t>(i)]));
        }
    }

    const M& phi() const noexcept { return m_phi; }

    // Phi v, on the structure when A has it.
    template <class V>
    V apply(const V& v) const {
        if constexpr (std::is_same_v<M, Matrix>)
            if (m_triangular) return m_triangular->apply(v);
        return m_phi * v;
    }

    // Phi p Phi^T (p symmetric), on the structure when A has it.
    M congruence(const M& p) const {
        if constexpr (std::is_same_v<M, Matrix>)
            if (m_triangular) return m_triangular->congruence(p);
        return mul(mul(m_phi, p), m_phi.transpose());
    }

    // Q_d = int_0^dt Phi(r) W Phi(r)^T dr, W_ij = S_ij (a_i + a_j) (the white noise that keeps the
    // coupled Gauss-Markov states stationary with lag-0 covariance S: d S/dt = -(a_i + a_j) S_ij + W_ij = 0).
    // Simpson's rule on r = 0, dt/2, dt; the Gauss-Markov block exactly S_ij (1 - phi_i phi_j).
    template <class S>
    M noise(const S& s) const {
        const auto n = m_phi.rows();
        const std::size_t m = m_gm.size();
        Small w(static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(m));
        for (std::size_t i = 0; i < m; ++i)
            for (std::size_t j = 0; j < m; ++j)
                w(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
                    s(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) * (m_rate[i] + m_rate[j]);
        M qd = M::Zero(n, n);
        for (std::size_t i = 0; i < m; ++i)
            for (std::size_t j = 0; j < m; ++j)
                qd(static_cast<Eigen::Index>(m_gm[i]), static_cast<Eigen::Index>(m_gm[j])) +=
                    w(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
        // Only the Gauss-Markov states that the source drives (rows of S not zero) meet W: the products on those
        // columns alone (one for the T or p source, two for the wind), the same sums without the zero terms.
        std::array<Eigen::Index, 16> active{};
        Eigen::Index k = 0;
        for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(m) && k < 16; ++i)
            if (!w.row(i).isZero()) active[static_cast<std::size_t>(k++)] = i;
        if (k == static_cast<Eigen::Index>(m) || k == 16) {
            qd += 4.0 * mul(mul(m_e_cols, w), m_e_cols.transpose()) + mul(mul(m_p_cols, w), m_p_cols.transpose());
        } else if (k > 0) {
            const auto idx = Eigen::Map<const Eigen::Array<Eigen::Index, Eigen::Dynamic, 1>>(active.data(), k);
            const Eigen::Matrix<double, M::RowsAtCompileTime, Eigen::Dynamic, 0, M::MaxRowsAtCompileTime, G> e =
                m_e_cols(Eigen::all, idx);
            const Eigen::Matrix<double, M::RowsAtCompileTime, Eigen::Dynamic, 0, M::MaxRowsAtCompileTime, G> p =
                m_p_cols(Eigen::all, idx);
            const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, G, G> wk = w(idx, idx);
            qd += 4.0 * mul(mul(e, wk), e.transpose()) + mul(mul(p, wk), p.transpose());
        }
        qd *= m_dt_s / 6.0;
        for (std::size_t i = 0; i < m; ++i)
            for (std::size_t j = 0; j < m; ++j)
                qd(static_cast<Eigen::Index>(m_gm[i]), static_cast<Eigen::Index>(m_gm[j])) =
                    s(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) * (1.0 - m_phi_gm[i] * m_phi_gm[j]);
        return qd;
    }

private:
    std::vector<std::size_t> m_gm;
    std::vector<double> m_rate, m_phi_gm;
    double m_dt_s;
    M m_phi;
    std::optional<Triangular> m_triangular;  // Phi on the structure (LinCovPlan's fixed-size matrices)
    Columns m_e_cols, m_p_cols;
};

// The augmented right-hand side: the simulator's rates in the atmosphere with the errors added
// as the Monte Carlo adds them, the ground of the radiative model shifted by the surface errors.
class AugmentedRhs {
public:
    AugmentedRhs(const AscentSimulator& sim, const AtmosphereField& atm, double launch_time_s,
                 const AtmosphereSample& surface, double time_s, bool venting, SunCache* sun)
        : m_sim(sim),
          m_atm(atm),
          m_launch_time_s(launch_time_s),
          m_surface(surface),
          m_time_s(time_s),
          m_venting(venting),
          m_sun(sun) {
        m_draw.axis = ErrorAxis::altitude;
        m_draw.coordinate = {0.0};
        m_draw.du_m_s = m_draw.dv_m_s = m_draw.dt_k = m_draw.dp_pa = {0.0};
    }

    PhysicalState operator()(const Eigen::Matrix<double, count, 1>& x) {
        PhysicalState s{};
        for (std::size_t i = 0; i < physical::count; ++i) s[i] = x(static_cast<Eigen::Index>(i));
        m_draw.du_m_s[0] = x(du);
        m_draw.dv_m_s[0] = x(dv);
        m_draw.dt_k[0] = x(dt);
        m_draw.dp_pa[0] = x(dp);
        AtmosphereSample ground = m_surface;
        ground.temperature_k += x(dt_surface);
        ground.pressure_pa += x(dp_surface);
        const ErrorDrawField field(m_atm, m_draw, m_launch_time_s);
        return m_sim.rate(field, m_launch_time_s, ground, s, m_time_s, m_venting, m_sun);
    }

private:
    const AscentSimulator& m_sim;
    const AtmosphereField& m_atm;
    double m_launch_time_s;
    AtmosphereSample m_surface;
    double m_time_s;
    bool m_venting;
    SunCache* m_sun;
    ErrorDraw m_draw;
};

// Central-difference steps per augmented state: small against the state's scale, large against
// the rounding of the simulator's rates.
double difference_step(std::size_t j, const PhysicalState& s, const AtmosphereSample& surface) {
    switch (j) {
        case physical::altitude:
            return 1.0;
        case physical::v_up:
            return 1e-3;
        case physical::t_gas:
        case physical::t_film:
            return 1e-2;
        case physical::gas_mass:
            return std::max(1e-5 * s[physical::gas_mass], 1e-6);
        case physical::lat:
        case physical::lon:
            return 1e-5;
        case du:
        case dv:
            return 1e-2;
        case dt:
            return 1e-2;
        case dp:
            return 1.0;  // replaced by 1e-5 of the pressure at the balloon (jacobian)
        case dt_surface:
            return 1e-2;
        case dp_surface:
            return 1e-5 * surface.pressure_pa;
        default:
            return 1e-3;
    }
}

Matrix jacobian(const AscentSimulator& sim, const AtmosphereField& atm, double launch_time_s,
                const AtmosphereSample& surface, const PhysicalState& state, double time_s, bool venting, bool analytic,
                SunCache* sun) {
    AugmentedRhs f(sim, atm, launch_time_s, surface, time_s, venting, sun);
    Eigen::Matrix<double, count, 1> x0 = Eigen::Matrix<double, count, 1>::Zero();
    for (std::size_t i = 0; i < physical::count; ++i) x0(static_cast<Eigen::Index>(i)) = state[i];
    Matrix a = Matrix::Zero();
    const bool thermal = sim.options().thermal != ThermalMode::air;
    for (std::size_t j = 0; j < count; ++j) {
        if (j == dt_surface || j == dp_surface || j == physical::t_gas || j == physical::t_film)
            if (!thermal) continue;  // the gas follows the air: these states do not enter
        if (analytic && (j == du || j == dv)) {
            // Eq. (1): dlat/dt = v / (M + z), dlon/dt = u / ((N + z) cos lat), in degrees.
            if (j == du)
                a(physical::lon, du) = 1.0 / metres_per_degree_lon(state[physical::lat], state[physical::altitude]);
            if (j == dv)
                a(physical::lat, dv) = 1.0 / metres_per_degree_lat(state[physical::lat], state[physical::altitude]);
            continue;
        }
        // For dp the step scales with the pressure at the balloon, not the ground.
        double h = difference_step(j, state, surface);
        if (j == dp)
            h = 1e-5 *
                atm.at(state[physical::lat], state[physical::lon], state[physical::altitude], launch_time_s + time_s)
                    .pressure_pa;
        Eigen::Matrix<double, count, 1> xp = x0, xm = x0;
        xp(static_cast<Eigen::Index>(j)) += h;
        xm(static_cast<Eigen::Index>(j)) -= h;
        // At the edge of the field (the launch altitude is the bottom of a forecast profile), the
        // side that leaves it is replaced by the nominal point: a one-sided difference there.
        const auto eval = [&](const Eigen::Matrix<double, count, 1>& x) -> std::optional<PhysicalState> {
            try {
                return f(x);
            } catch (const DataError&) {
                return std::nullopt;
            }
        };
        std::optional<PhysicalState> fp = eval(xp), fm = eval(xm);
        double span = 2.0 * h;
        if (!fp || !fm) {
            span = h;
            if (!fp) fp = f(x0);
            if (!fm) fm = f(x0);
        }
        for (std::size_t i = 0; i < physical::count; ++i)
            a(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = ((*fp)[i] - (*fm)[i]) / span;
    }
    if (analytic) {
        // dz/dt = Vz (off the ground).
        a.row(physical::altitude).setZero();
        a(physical::altitude, physical::v_up) = 1.0;
        if (state[physical::altitude] <= sim.balloon().launch_altitude_m && state[physical::v_up] <= 0.0) {
            // Resting on the ground: the simulator holds z; keep its own (numeric) row.
            Eigen::Matrix<double, count, 1> xp = x0, xm = x0;
            xp(physical::v_up) += 1e-3;
            xm(physical::v_up) -= 1e-3;
            a(physical::altitude, physical::v_up) = (f(xp)[physical::altitude] - f(xm)[physical::altitude]) / 2e-3;
        }
    }
    return a;
}

// The Jacobian by forward-mode differentiation of the simulator's own right-hand side
// (detail::balloon_rates on Dual numbers; docs/dispersion.md, "The analytic Jacobian"). Only what is
// not a formula is differenced: the atmosphere field's gradient in altitude, latitude and longitude
// (an interpolation of data: central differences of the field alone, 1 m and 1e-5 deg as before) and the
// WGS84 radii in latitude. The sine of the sun's elevation comes with its derivatives in latitude and
// longitude from the series (SunCache::with_gradient).
// The dual numbers carry 12 of the 13 inputs: the wind errors du, dv enter the right-hand side only in
// Eq. (1), dlat/dt = (v + dv) / (M + z), dlon/dt = (u + du) / ((N + z) cos lat), so their two entries are
// set from that formula (dual_jacobian) and the gradient is one SIMD packet shorter (6 of 2, no scalar
// tail; about a quarter faster per operation than 13 wide in a micro-benchmark).
constexpr int n_dual = static_cast<int>(count) - 1;
// The dual input of augmented state j (-1 for du and dv).
constexpr int dual_index(std::size_t j) {
    if (j < physical::count) return static_cast<int>(j);
    if (j == du || j == dv) return -1;
    return static_cast<int>(j) - 2;
}
using D = Dual<n_dual>;

detail::RateInputs<D> dual_inputs(const AscentSimulator& sim, const AtmosphereField& atm, double launch_time_s,
                                  const AtmosphereSample& surface, const PhysicalState& state, double time_s,
                                  SunCache* sun) {
    const double z = state[physical::altitude], lat = state[physical::lat], lon = state[physical::lon];
    const double t_abs = launch_time_s + time_s;
    const AtmosphereSample a0 = atm.at(lat, lon, z, t_abs);
    // (f(+h) - f(-h)) / 2h of the five fields; one-sided where one side leaves the field (the bottom of a
    // forecast profile at the launch altitude).
    using Sample5 = Eigen::Matrix<double, 5, 1>;
    const auto as_vector = [](const AtmosphereSample& a) {
        return Sample5(a.u_m_s, a.v_m_s, a.temperature_k, a.pressure_pa, a.density_kg_m3);
    };
    const auto field_gradient = [&](double dz, double dlat, double dlon) -> Sample5 {
        const auto at = [&](double s) -> std::optional<Sample5> {
            try {
                return as_vector(atm.at(lat + s * dlat, lon + s * dlon, z + s * dz, t_abs));
            } catch (const DataError&) {
                return std::nullopt;
            }
        };
        const double h = dz + dlat + dlon;
        const std::optional<Sample5> up = at(1.0), dn = at(-1.0);
        if (up && dn) return (*up - *dn) / (2.0 * h);
        if (up) return (*up - as_vector(a0)) / h;
        if (dn) return (as_vector(a0) - *dn) / h;
        return Sample5::Zero();
    };
    const Sample5 g_z = field_gradient(1.0, 0.0, 0.0), g_lat = field_gradient(0.0, 1e-5, 0.0),
                  g_lon = field_gradient(0.0, 0.0, 1e-5);
    const Sample5 v0 = as_vector(a0);
    std::array<D, 5> base;
    for (int i = 0; i < 5; ++i) {
        base[static_cast<std::size_t>(i)] = D(v0(i));
        base[static_cast<std::size_t>(i)].d(physical::altitude) = g_z(i);
        base[static_cast<std::size_t>(i)].d(physical::lat) = g_lat(i);
        base[static_cast<std::size_t>(i)].d(physical::lon) = g_lon(i);
    }
    // The errors as the Monte Carlo adds them (ErrorDrawField): u + du, v + dv, T + dT, p + dp, the
    // density from the perturbed p and T.
    detail::RateInputs<D> in;
    const D t_err = base[2] + D::input(0.0, dual_index(dt)), p_err = base[3] + D::input(0.0, dual_index(dp));
    in.air.u_m_s = base[0];  // + du, + dv: dual_jacobian
    in.air.v_m_s = base[1];
    in.air.temperature_k = t_err;
    in.air.pressure_pa = p_err;
    in.air.density_kg_m3 = base[4] * (p_err / base[3]) * (base[2] / t_err);
    in.altitude_m = D::input(z, physical::altitude);
    in.v_up_m_s = D::input(state[physical::v_up], physical::v_up);
    in.t_gas_k = D::input(state[physical::t_gas], physical::t_gas);
    in.t_film_k = D::input(state[physical::t_film], physical::t_film);
    in.gas_mass_kg = D::input(state[physical::gas_mass], physical::gas_mass);
    in.lat_deg = D::input(lat, physical::lat);
    in.lon_deg = D::input(lon, physical::lon);
    in.surface_pressure_pa = D::input(surface.pressure_pa, dual_index(dp_surface));
    in.ground_temperature_k = D::input(surface.temperature_k, dual_index(dt_surface));
    if (sim.options().thermal != ThermalMode::air) {
        SunCache own;
        SunCache& cache = sun != nullptr ? *sun : own;
        // sin(elevation) with its derivatives in latitude and longitude from the series itself (the heat balance
        // takes the sine only).
        const SunPosition s0 = cache.with_gradient(lat, lon, t_abs);
        in.sun_elevation_rad = D(s0.elevation_rad);
        in.sin_sun_elevation = D(s0.sin_elevation);
        in.sin_sun_elevation.d(physical::lat) = s0.dsin_elevation_dlat_per_deg;
        in.sin_sun_elevation.d(physical::lon) = s0.dsin_elevation_dlon_per_deg;
        in.sun_distance_factor = s0.distance_factor;
    }
    return in;
}

Matrix dual_jacobian(const AscentSimulator& sim, const AtmosphereField& atm, double launch_time_s,
                     const AtmosphereSample& surface, const PhysicalState& state, double time_s, bool venting,
                     SunCache* sun) {
    const detail::RateInputs<D> in = dual_inputs(sim, atm, launch_time_s, surface, state, time_s, sun);
    const detail::Rates<D> r =
        detail::balloon_rates(sim.balloon(), sim.options().thermal, venting, sim.balloon().launch_altitude_m, in);
    Matrix a = Matrix::Zero();
    const std::array<const D*, physical::count> rows{&r.dz, &r.dvz, &r.dt_gas, &r.dt_film, &r.dm, &r.dlat, &r.dlon};
    for (std::size_t i = 0; i < physical::count; ++i)
        for (std::size_t j = 0; j < count; ++j)
            if (dual_index(j) >= 0)
                a(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = rows[i]->d(dual_index(j));
    // Eq. (1): d(dlat/dt)/d(dv) = 1 / (M + z), d(dlon/dt)/d(du) = 1 / ((N + z) cos lat), in degrees per metre.
    a(physical::lat, dv) = 1.0 / metres_per_degree_lat(state[physical::lat], state[physical::altitude]);
    a(physical::lon, du) = 1.0 / metres_per_degree_lon(state[physical::lat], state[physical::altitude]);
    return a;
}

}  // namespace

PositionErrorTerms interpolate(const PositionErrorTerms& a, const PositionErrorTerms& b, double f) {
    const auto mix = [f](double x, double y) { return x + f * (y - x); };
    return {mix(a.east_wind, b.east_wind), mix(a.east_p, b.east_p),         mix(a.east_t, b.east_t),
            mix(a.east_m, b.east_m),       mix(a.north_wind, b.north_wind), mix(a.north_p, b.north_p),
            mix(a.north_t, b.north_t),     mix(a.north_m, b.north_m),       mix(a.cross_wind, b.cross_wind),
            mix(a.cross_p, b.cross_p),     mix(a.cross_t, b.cross_t),       mix(a.cross_m, b.cross_m)};
}

namespace {

// u of the saltation matrix S = I + u grad_g^T: (f+ - f-) / (grad_g . f- + dg/dt).
Eigen::VectorXd saltation_column(const Eigen::VectorXd& f_minus, const Eigen::VectorXd& f_plus,
                                 const Eigen::RowVectorXd& grad_g, double dg_dt) {
    const double rate = grad_g.dot(f_minus) + dg_dt;
    if (!(rate > 0.0))
        throw DataError(fmt::format(
            "LinCov: the mode switch is not a transversal crossing (dg/dt = {:g} along the nominal before it)", rate));
    return (f_plus - f_minus) / rate;
}

}  // namespace

Eigen::MatrixXd saltation_matrix(const Eigen::VectorXd& f_minus, const Eigen::VectorXd& f_plus,
                                 const Eigen::RowVectorXd& grad_g, double dg_dt) {
    if (f_minus.size() != f_plus.size() || f_minus.size() != grad_g.size())
        throw DataError("LinCov saltation: f-, f+ and grad g must have one size");
    const auto n = f_minus.size();
    return Eigen::MatrixXd::Identity(n, n) + saltation_column(f_minus, f_plus, grad_g, dg_dt) * grad_g;
}

namespace {

// The design-volume event of the nominal ascent (docs/dispersion.md, "The venting phase"): the guard
// g = M - M_cap = M - p_a V_max / (R_g T_g) (zero when the gas just fills the design volume; the
// simulator's own test, AscentSimulator::overfull), its gradient in the augmented state (Dual), its
// explicit rate in time (the field's time dependence at a fixed place, central differences over
// +-30 s), and the right-hand sides of the two modes there: u of S = I + u grad_g^T.
struct EventTerms {
    Eigen::Matrix<double, count, 1> u, grad_g;
};

EventTerms event_terms(const AscentSimulator& sim, const AtmosphereField& atm, double launch_time_s,
                       const AtmosphereSample& surface, const PhysicalState& state, double time_s, SunCache* sun) {
    const Balloon& b = sim.balloon();
    const bool thermal_off = sim.options().thermal == ThermalMode::air;
    const double v_max = b.design_volume_m3, r_gas = b.gas.r_j_kg_k;
    const detail::RateInputs<D> in = dual_inputs(sim, atm, launch_time_s, surface, state, time_s, sun);
    const D t_gas = thermal_off ? in.air.temperature_k : in.t_gas_k;
    const D g = in.gas_mass_kg - in.air.pressure_pa * v_max / (r_gas * t_gas);
    const auto guard_at = [&](double t) -> std::optional<double> {
        try {
            const AtmosphereSample a =
                atm.at(state[physical::lat], state[physical::lon], state[physical::altitude], launch_time_s + t);
            const double tg = thermal_off ? a.temperature_k : state[physical::t_gas];
            return state[physical::gas_mass] - a.pressure_pa * v_max / (r_gas * tg);
        } catch (const DataError&) {
            return std::nullopt;
        }
    };
    constexpr double h = 30.0;
    const std::optional<double> up = guard_at(time_s + h), dn = guard_at(time_s - h);
    const double dg_dt = up && dn ? (*up - *dn) / (2.0 * h) : 0.0;
    Eigen::VectorXd f_minus = Eigen::VectorXd::Zero(count), f_plus = Eigen::VectorXd::Zero(count);
    const PhysicalState rm = sim.rate(atm, launch_time_s, surface, state, time_s, false, sun);
    const PhysicalState rp = sim.rate(atm, launch_time_s, surface, state, time_s, true, sun);
    for (std::size_t i = 0; i < physical::count; ++i) {
        f_minus(static_cast<Eigen::Index>(i)) = rm[i];
        f_plus(static_cast<Eigen::Index>(i)) = rp[i];
    }
    EventTerms e;
    e.grad_g.setZero();  // g does not depend on the wind errors
    for (std::size_t j = 0; j < count; ++j)
        if (dual_index(j) >= 0) e.grad_g(static_cast<Eigen::Index>(j)) = g.d(dual_index(j));
    e.u = saltation_column(f_minus, f_plus, e.grad_g.transpose(), dg_dt);
    return e;
}

// S P S^T for S = I + u v^T, P symmetric: P + u (P v)^T + (P v) u^T + (v^T P v) u u^T.
Matrix saltate(const Matrix& p, const Eigen::Matrix<double, count, 1>& u, const Eigen::Matrix<double, count, 1>& v) {
    const Eigen::Matrix<double, count, 1> pv = p * v;
    return p + u * pv.transpose() + pv * u.transpose() + v.dot(pv) * (u * u.transpose());
}

}  // namespace

DiscreteStep discrete_step(Eigen::MatrixXd a, const std::vector<std::size_t>& gm, const std::vector<double>& length_m,
                           const Eigen::MatrixXd& stationary, double ds_m, double dt_s) {
    const StepTransition<Eigen::MatrixXd, Eigen::Dynamic> step(std::move(a), gm, length_m, ds_m, dt_s);
    return {step.phi(), step.noise(stationary)};
}

Matrix rhs_jacobian(const AscentSimulator& simulator, const AtmosphereField& atmosphere, double launch_time_s,
                    const AtmosphereSample& surface, const PhysicalState& state, double time_s, bool venting,
                    SunCache* sun) {
    // Thermal model off and venting: the gas temperature's rate is a difference of the field along the
    // path (AscentSimulator), so its derivative in altitude would be a second difference: that case keeps
    // the difference Jacobian.
    if (simulator.options().thermal == ThermalMode::air && venting)
        return jacobian(simulator, atmosphere, launch_time_s, surface, state, time_s, venting, true, sun);
    return dual_jacobian(simulator, atmosphere, launch_time_s, surface, state, time_s, venting, sun);
}

Matrix rhs_jacobian_differences(const AscentSimulator& simulator, const AtmosphereField& atmosphere,
                                double launch_time_s, const AtmosphereSample& surface, const PhysicalState& state,
                                double time_s, bool venting, SunCache* sun) {
    return jacobian(simulator, atmosphere, launch_time_s, surface, state, time_s, venting, true, sun);
}

Matrix rhs_jacobian_numeric(const AscentSimulator& simulator, const AtmosphereField& atmosphere, double launch_time_s,
                            const AtmosphereSample& surface, const PhysicalState& state, double time_s, bool venting) {
    return jacobian(simulator, atmosphere, launch_time_s, surface, state, time_s, venting, false, nullptr);
}

}  // namespace lincov

namespace {

using lincov::Matrix;

// One independent source of error: its share of the stationary covariance of (du, dv, dT, dp),
// and of the gas mass.
struct Source {
    Eigen::Matrix4d stationary = Eigen::Matrix4d::Zero();
    double var_gas_mass_kg2 = 0.0;
};

// The launch state in the perturbed atmosphere: the errors at the launch site set the gas and
// film temperature at launch (launch_state: T_air + superheat, T_air) and the ground of the
// radiative model; the gas-mass error is the gas-mass state's initial value.
Matrix initial_covariance(const Source& s, bool thermal) {
    Eigen::Matrix<double, lincov::count, 4> map = Eigen::Matrix<double, lincov::count, 4>::Zero();
    map(lincov::du, 0) = 1.0;
    map(lincov::dv, 1) = 1.0;
    map(lincov::dt, 2) = 1.0;
    map(lincov::dp, 3) = 1.0;
    if (thermal) {
        map(lincov::dt_surface, 2) = 1.0;
        map(lincov::dp_surface, 3) = 1.0;
        map(physical::t_gas, 2) = 1.0;
        map(physical::t_film, 2) = 1.0;
    }
    Matrix p = map * s.stationary * map.transpose();
    p(physical::gas_mass, physical::gas_mass) += s.var_gas_mass_kg2;
    return p;
}

PhysicalState physical_state(const TrajectoryPoint& p) {
    return {p.altitude_m, p.v_up_m_s, p.t_gas_k, p.t_film_k, p.gas_mass_kg, p.lat_deg, p.lon_deg};
}

// (dE_h, dN_h) = J X: dE_h = (N + z) cos(lat) dlon - (V_E/Vz) dz, dN_h = (M + z) dlat - (V_N/Vz) dz.
Eigen::Matrix<double, 2, lincov::count> position_map(const TrajectoryPoint& pt) {
    Eigen::Matrix<double, 2, lincov::count> j = Eigen::Matrix<double, 2, lincov::count>::Zero();
    j(0, physical::lon) = metres_per_degree_lon(pt.lat_deg, pt.altitude_m);
    j(0, physical::altitude) = -pt.v_east_m_s / pt.v_up_m_s;
    j(1, physical::lat) = metres_per_degree_lat(pt.lat_deg, pt.altitude_m);
    j(1, physical::altitude) = -pt.v_north_m_s / pt.v_up_m_s;
    return j;
}

// (dE, dN) at the point's fixed time: the position map without the altitude terms (the float phase's entry:
// a float row is a fixed time, docs/planning.md "Float entry").
Eigen::Matrix<double, 2, lincov::count> fixed_time_position_map(const TrajectoryPoint& pt) {
    Eigen::Matrix<double, 2, lincov::count> j = position_map(pt);
    j(0, physical::altitude) = j(1, physical::altitude) = 0.0;
    return j;
}

}  // namespace

struct LinCovPlan::StepCache {
    std::mutex mutex;
    std::array<double, lincov::n_gm> z_m{};
    std::shared_ptr<const void> steps;  // std::vector<lincov::BlockStep>, one per m_steps
};

LinCovPlan::LinCovPlan(const AscentSimulator& simulator, const AtmosphereField& forecast, double launch_time_s,
                       const LinCovOptions& options)
    : m_step_cache(std::make_shared<StepCache>()) {
    if (!(options.step_s > 0.0)) throw DataError(fmt::format("the LinCov step must be > 0 s, not {}", options.step_s));
    SimulationOptions so = simulator.options();
    so.output_dt_s = options.step_s;
    so.output_altitudes_m.clear();
    so.output_stop_point = false;
    const AscentSimulator sim(simulator.balloon(), so);
    m_nominal = sim.run(forecast, launch_time_s);
    const Balloon& b = sim.balloon();
    const auto& pts = m_nominal.points;
    const AtmosphereSample surface =
        forecast.at(b.launch_lat_deg, b.launch_lon_deg, b.launch_altitude_m, launch_time_s);
    m_thermal = so.thermal != ThermalMode::air;
    m_propagation = options.propagation;

    if (!(options.min_ascent_rate_m_s > 0.0))
        throw DataError(
            fmt::format("the LinCov ascent-rate floor must be > 0 m/s, not {}", options.min_ascent_rate_m_s));
    // The linearised ascent: while the balloon rises, through the design-volume event (its saltation
    // matrix) and the venting phase, up to where the ascent rate falls below the floor into float.
    const std::optional<TrajectoryPoint>& event = m_nominal.venting_start;
    const double t_event = event ? event->time_s : std::numeric_limits<double>::infinity();
    const auto venting_at = [&](const TrajectoryPoint& p) { return p.time_s > t_event; };
    std::size_t last = 0;  // one past the last point used
    bool lifted = false;
    std::string end;
    for (; last < pts.size(); ++last) {
        const auto& p = pts[last];
        if (venting_at(p) && !(p.v_up_m_s >= options.min_ascent_rate_m_s)) {
            end = fmt::format(
                "above it the ascent rate falls below {:g} m/s as the balloon decelerates into float{}, where a "
                "fixed altitude has no linear response (the position error dE - (V_E/Vz) dz grows as 1/Vz)",
                options.min_ascent_rate_m_s,
                m_nominal.reached_float ? fmt::format(" (at {:.0f} m)", m_nominal.float_altitude_m) : "");
            break;
        }
        if (p.v_up_m_s > 0.0) lifted = true;
        if (lifted && !(p.v_up_m_s > 0.0)) {
            end = fmt::format("the balloon stops rising at {:.0f} m", p.altitude_m);
            break;
        }
    }
    if (end.empty())
        end = m_nominal.complete ? fmt::format("the ascent ends there ({})", m_nominal.stop_reason)
                                 : fmt::format("the simulation ended there: {}", m_nominal.stop_reason);
    if (last < 2) throw DataError(fmt::format("LinCov: the nominal ascent does not rise ({})", end));
    m_last = last;
    const bool through_event = event && last > 0 && pts[last - 1].time_s > t_event;
    m_note = fmt::format("LinCov along the nominal ascent every {} s up to {:.0f} m{}: {}", options.step_s,
                         pts[last - 1].altitude_m,
                         through_event ? fmt::format(" (the envelope reaches its design volume at {:.0f} m: the "
                                                     "switch into venting by its saltation matrix, the venting "
                                                     "phase linearised)",
                                                     event->altitude_m)
                                       : "",
                         end);
    // One sun cache for every right-hand side of the ascent: its orbital terms once per 10 min of
    // flight, not once per difference (the values are those of a fresh cache).
    SunCache sun;
    const bool differences = options.jacobian == LinCovJacobian::central_differences;
    auto jac_at = [&](const TrajectoryPoint& p, bool venting) {
        Matrix a = differences ? lincov::rhs_jacobian_differences(sim, forecast, launch_time_s, surface,
                                                                  physical_state(p), p.time_s, venting, &sun)
                               : lincov::rhs_jacobian(sim, forecast, launch_time_s, surface, physical_state(p),
                                                      p.time_s, venting, &sun);
        // The structure the block propagation relies on: the error states' rows are zero (their dynamics,
        // the Gauss-Markov decay, is set per step from the error models).
        if (!a.bottomRows<lincov::n_a>().isZero())
            throw DataError(fmt::format("LinCov: the Jacobian at {:.0f} s has rates of the error states", p.time_s));
        return a;
    };
    if (options.covariance_stride < 1)
        throw DataError(fmt::format("the LinCov covariance stride must be >= 1, not {}", options.covariance_stride));
    // The covariance steps from point to point up to the first rising point (its first row), then every
    // covariance_stride points, the last point always one of them.
    const auto stride = static_cast<std::size_t>(options.covariance_stride);
    std::size_t first_rising = 0;
    while (first_rising < last && !(pts[first_rising].v_up_m_s > 0.0)) ++first_rising;
    m_steps.reserve(last + 1);
    Matrix a_prev = jac_at(pts[0], venting_at(pts[0]));
    for (std::size_t k = 0, n = 1; k + 1 < last; k = n) {
        n = k < first_rising ? k + 1 : std::min(k + stride, last - 1);
        const TrajectoryPoint& p = pts[k];
        const TrajectoryPoint& q = pts[n];
        const Matrix a_next = jac_at(q, venting_at(q));
        if (event && p.time_s <= t_event && t_event < q.time_s) {
            // The step holds the event: up to it in the ascent mode, the saltation, on in the venting mode.
            const TrajectoryPoint& e = *event;
            if (e.time_s > p.time_s) {
                Step before;
                before.a_mid = 0.5 * (a_prev + jac_at(e, false));
                before.dt_s = e.time_s - p.time_s;
                before.dz_m = e.altitude_m - p.altitude_m;
                before.point = n;
                before.ends_at_point = false;
                m_steps.push_back(before);
            }
            const lincov::EventTerms terms =
                lincov::event_terms(sim, forecast, launch_time_s, surface, physical_state(e), e.time_s, &sun);
            Step after;
            after.a_mid = 0.5 * (jac_at(e, true) + a_next);
            after.dt_s = q.time_s - e.time_s;
            after.dz_m = q.altitude_m - e.altitude_m;
            after.point = n;
            after.saltation = true;
            after.u = terms.u;
            after.v = terms.grad_g;
            m_steps.push_back(after);
        } else {
            Step st;
            st.a_mid = 0.5 * (a_prev + a_next);
            st.dt_s = q.time_s - p.time_s;
            st.dz_m = q.altitude_m - p.altitude_m;
            st.point = n;
            m_steps.push_back(st);
        }
        a_prev = a_next;
    }
}

LinCovResult LinCovPlan::propagate(const PropagationModels& models) const {
    if (models.kernel_u || models.kernel_v || models.kernel_t || models.kernel_p)
        throw DataError(
            "LinCov needs the exponential fits R0 exp(-|dz|/Z) (Gauss-Markov in altitude); an empirical "
            "covariance C(z1, z2) goes through Eq. (10) with the empirical covariance");
    for (const ExponentialModel* e : {&models.u, &models.v, &models.t, &models.p})
        if (!(e->r0 >= 0.0) || !(e->z_m > 0.0))
            throw DataError(fmt::format("LinCov needs R0 >= 0 and Z > 0, got R0 = {} and Z = {} m", e->r0, e->z_m));
    const double rho_uv = models.uv_correlation, rho_tp = models.tp_correlation;
    if (std::abs(rho_uv) > 1.0 || std::abs(rho_tp) > 1.0)
        throw DataError(fmt::format("LinCov: correlations must lie in [-1, 1], got u-v {} and T-p {}", rho_uv, rho_tp));
    LinCovResult out;
    out.nominal = m_nominal;
    out.note = m_note;
    const auto& pts = m_nominal.points;
    const double c_uv = rho_uv * std::sqrt(models.u.r0 * models.v.r0),
                 c_tp = rho_tp * std::sqrt(models.t.r0 * models.p.r0);
    // Sources: 0 wind (u, v), 1 p, 2 T, 3 gas mass, 4 T and p jointly (only with a T-p correlation).
    std::vector<Source> sources(rho_tp != 0.0 ? 5 : 4);
    sources[0].stationary(0, 0) = models.u.r0;
    sources[0].stationary(1, 1) = models.v.r0;
    sources[0].stationary(0, 1) = sources[0].stationary(1, 0) = c_uv;
    sources[1].stationary(3, 3) = models.p.r0;
    sources[2].stationary(2, 2) = models.t.r0;
    sources[3].var_gas_mass_kg2 = models.sigma_gas_mass_kg * models.sigma_gas_mass_kg;
    if (sources.size() == 5) {
        sources[4].stationary(2, 2) = models.t.r0;
        sources[4].stationary(3, 3) = models.p.r0;
        sources[4].stationary(2, 3) = sources[4].stationary(3, 2) = c_tp;
    }
    // The gas-mass source has no noise and a rank-one start, sigma_M^2 e_M e_M^T: its covariance stays
    // v v^T with v = Phi ... Phi sigma_M e_M, propagated as that vector (one product per step, not two
    // of matrices). The others as covariances.
    constexpr std::size_t gas = 3;
    std::vector<Matrix> cov;
    cov.reserve(sources.size());
    for (const Source& s : sources) cov.push_back(initial_covariance(s, m_thermal));
    Eigen::Matrix<double, lincov::count, 1> gas_column = Eigen::Matrix<double, lincov::count, 1>::Zero();
    gas_column(physical::gas_mass) = std::sqrt(sources[gas].var_gas_mass_kg2);

    const std::vector<std::size_t> gm{lincov::du, lincov::dv, lincov::dt, lincov::dp};
    const std::vector<double> lengths{models.u.z_m, models.v.z_m, models.t.z_m, models.p.z_m};
    // Each source's position covariance c[s] (J P_s J^T, c[gas] from the gas column with the map j) with the
    // T-p cross part (joint - T alone - p alone) shared half and half between the T and p terms.
    const auto finish_terms = [&](std::array<Eigen::Matrix2d, 5>& c, const Eigen::Matrix<double, 2, lincov::count>& j) {
        const Eigen::Vector2d jv = j * gas_column;
        c[gas] = jv * jv.transpose();
        if (sources.size() == 5) {
            const Eigen::Matrix2d cross = 0.5 * (c[4] - c[1] - c[2]);
            c[1] += cross;
            c[2] += cross;
        }
    };
    // The float phase's start at the last row: the covariance of (E, N, du, dv) with the position at that
    // point's fixed time (c from fixed_time_position_map, every source), its cross-covariance with the wind
    // states the wind source's J_t P e_du, J_t P e_dv, and the wind states' own (du, dv) block.
    auto set_entry = [&](std::array<Eigen::Matrix2d, 5>& c, const Eigen::Vector2d& j_du, const Eigen::Vector2d& j_dv,
                         const Eigen::Matrix2d& wind_states) {
        finish_terms(c, fixed_time_position_map(pts[m_last - 1]));
        const Eigen::Matrix2d pos = c[0] + c[1] + c[2] + c[3];
        Eigen::Matrix4d e = Eigen::Matrix4d::Zero();
        e.topLeftCorner<2, 2>() = 0.5 * (pos + pos.transpose());
        e.block<2, 1>(0, 2) = j_du;
        e.block<2, 1>(0, 3) = j_dv;
        e.block<1, 2>(2, 0) = j_du.transpose();
        e.block<1, 2>(3, 0) = j_dv.transpose();
        e.bottomRightCorner<2, 2>() = 0.5 * (wind_states + wind_states.transpose());
        out.end_position_wind_cov = e;
    };
    // The row at point k (at its altitude) from each source's position covariance c[s]. With a covariance stride,
    // first the rows of the points since the last row (at the previous step's end): each term linear in altitude
    // between the two rows.
    std::optional<std::size_t> last_row;
    auto add_row = [&](std::size_t k, std::array<Eigen::Matrix2d, 5>& c) {
        const TrajectoryPoint& p = pts[k];
        finish_terms(c, position_map(p));
        DispersionRow r;
        r.altitude_m = p.altitude_m;
        r.time_s = p.time_s;
        r.lat_deg = p.lat_deg;
        r.lon_deg = p.lon_deg;
        r.terms = {c[0](0, 0), c[1](0, 0), c[2](0, 0), c[3](0, 0), c[0](1, 1), c[1](1, 1),
                   c[2](1, 1), c[3](1, 1), c[0](0, 1), c[1](0, 1), c[2](0, 1), c[3](0, 1)};
        if (last_row && k > *last_row + 1) {
            const DispersionRow lo = out.rows.back();
            for (std::size_t j = *last_row + 1; j < k; ++j) {
                const TrajectoryPoint& q = pts[j];
                if (!(q.v_up_m_s > 0.0)) continue;
                const double f = (q.altitude_m - lo.altitude_m) / (r.altitude_m - lo.altitude_m);
                DispersionRow m;
                m.altitude_m = q.altitude_m;
                m.time_s = q.time_s;
                m.lat_deg = q.lat_deg;
                m.lon_deg = q.lon_deg;
                m.terms = lincov::interpolate(lo.terms, r.terms, f);
                out.rows.push_back(m);
            }
        }
        out.rows.push_back(r);
        last_row = k;
    };
    if (m_propagation == LinCovPropagation::blocks) {
        // Each source on its own states (docs/dispersion.md, "The propagation on the structure of A"): the
        // wind on (du, dv), p on (dp, dp_s), T on (dT, dT_s), T and p jointly on all four; the Gauss-Markov
        // states first.
        using Pair = lincov::SourceBlocks<2, 2>;
        using Single = lincov::SourceBlocks<2, 1>;
        using Joint = lincov::SourceBlocks<4, 2>;
        constexpr Eigen::Index e_du = 0, e_dv = 1, e_dt = 2, e_dp = 3, e_dts = 4, e_dps = 5;
        Pair wind(cov[0], {e_du, e_dv}, sources[0].stationary);
        Single pressure(cov[1], {e_dp, e_dps}, sources[1].stationary);
        Single temperature(cov[2], {e_dt, e_dts}, sources[2].stationary);
        std::optional<Joint> joint;
        if (sources.size() == 5)
            joint.emplace(cov[4], std::array<Eigen::Index, 4>{e_dt, e_dp, e_dts, e_dps}, sources[4].stationary);
        const std::array<double, lincov::n_gm> z{models.u.z_m, models.v.z_m, models.t.z_m, models.p.z_m};
        // The steps' transitions for these lengths: from the cache when the last propagation had them.
        using BlockSteps = std::vector<lincov::BlockStep>;
        std::shared_ptr<const BlockSteps> block_steps;
        {
            const std::lock_guard<std::mutex> lock(m_step_cache->mutex);
            if (m_step_cache->steps && m_step_cache->z_m == z)
                block_steps = std::static_pointer_cast<const BlockSteps>(m_step_cache->steps);
        }
        if (!block_steps) {
            auto fresh = std::make_shared<BlockSteps>();
            fresh->reserve(m_steps.size());
            for (const Step& st : m_steps) fresh->push_back(lincov::block_step(st.a_mid, z, st.dz_m, st.dt_s));
            block_steps = fresh;
            const std::lock_guard<std::mutex> lock(m_step_cache->mutex);
            m_step_cache->z_m = z;
            m_step_cache->steps = block_steps;
        }
        auto row = [&](std::size_t k) {
            if (!(pts[k].v_up_m_s > 0.0)) return;
            const auto terms = [&](const Eigen::Matrix<double, 2, lincov::count>& j) {
                const Eigen::Matrix<double, 2, physical::count> jx = j.leftCols<static_cast<int>(physical::count)>();
                std::array<Eigen::Matrix2d, 5> c;
                c[0] = wind.position(jx);
                c[1] = pressure.position(jx);
                c[2] = temperature.position(jx);
                if (joint) c[4] = joint->position(jx);
                return c;
            };
            std::array<Eigen::Matrix2d, 5> c = terms(position_map(pts[k]));
            add_row(k, c);
            if (k + 1 == m_last) {
                const Eigen::Matrix<double, 2, lincov::count> jt = fixed_time_position_map(pts[k]);
                const Eigen::Matrix<double, 2, physical::count> jx = jt.leftCols<static_cast<int>(physical::count)>();
                std::array<Eigen::Matrix2d, 5> e = terms(jt);
                set_entry(e, wind.position_cross(jx, 0), wind.position_cross(jx, 1), wind.errors());
            }
        };
        row(0);
        for (std::size_t i = 0; i < m_steps.size(); ++i) {
            const Step& st = m_steps[i];
            if (st.saltation) {
                // The design-volume event: dX+ = S dX-, S = I + u v^T (u on the physical states: f+ - f-).
                wind.saltate(st.u, st.v);
                pressure.saltate(st.u, st.v);
                temperature.saltate(st.u, st.v);
                if (joint) joint->saltate(st.u, st.v);
                gas_column += st.u * st.v.dot(gas_column);
            }
            const lincov::BlockStep& step = (*block_steps)[i];
            wind.step(step);
            pressure.step(step);
            temperature.step(step);
            if (joint) joint->step(step);
            gas_column = step.phi.apply(gas_column);
            if (st.ends_at_point) row(st.point);
        }
        return out;
    }
    auto row = [&](std::size_t k) {
        if (!(pts[k].v_up_m_s > 0.0)) return;
        const auto terms = [&](const Eigen::Matrix<double, 2, lincov::count>& j) {
            std::array<Eigen::Matrix2d, 5> c;
            for (std::size_t s = 0; s < sources.size(); ++s)
                if (s != gas) c[s] = lincov::mul(lincov::mul(j, cov[s]), j.transpose());
            return c;
        };
        std::array<Eigen::Matrix2d, 5> c = terms(position_map(pts[k]));
        add_row(k, c);
        if (k + 1 == m_last) {
            const Eigen::Matrix<double, 2, lincov::count> jt = fixed_time_position_map(pts[k]);
            const Matrix& w = cov[0];
            std::array<Eigen::Matrix2d, 5> e = terms(jt);
            set_entry(e, jt * w.col(lincov::du), jt * w.col(lincov::dv),
                      w.block<2, 2>(static_cast<Eigen::Index>(lincov::du), static_cast<Eigen::Index>(lincov::du)));
        }
    };
    row(0);
    for (const Step& st : m_steps) {
        if (st.saltation) {
            // The design-volume event: dX+ = S dX-, S = I + u v^T.
            for (std::size_t s = 0; s < sources.size(); ++s)
                if (s != gas) cov[s] = lincov::saltate(cov[s], st.u, st.v);
            gas_column += st.u * st.v.dot(gas_column);
        }
        const lincov::StepTransition<Matrix, static_cast<int>(lincov::n_gm)> step(st.a_mid, gm, lengths, st.dz_m,
                                                                                  st.dt_s);
        for (std::size_t s = 0; s < sources.size(); ++s) {
            if (s == gas) continue;
            cov[s] = step.congruence(cov[s]);
            if (!sources[s].stationary.isZero()) cov[s] += step.noise(sources[s].stationary);
        }
        gas_column = step.apply(gas_column);
        if (st.ends_at_point) row(st.point);
    }
    return out;
}

LinCovResult lincov_dispersion(const AscentSimulator& simulator, const AtmosphereField& forecast, double launch_time_s,
                               const PropagationModels& models, const LinCovOptions& options) {
    return LinCovPlan(simulator, forecast, launch_time_s, options).propagate(models);
}

SigmaBand lincov_sigma_band(const LinCovPlan& plan, const PropagationModels& models, const ParameterUncertainty& u) {
    if (u.draws < 2) throw DataError(fmt::format("the parameter band needs at least 2 draws, not {}", u.draws));
    const std::optional<ParameterInterval>* intervals[4] = {&u.u, &u.v, &u.t, &u.p};
    const char* names[4] = {"u", "v", "t", "p"};
    for (int k = 0; k < 4; ++k)
        if (*intervals[k]) {
            const ParameterInterval& i = **intervals[k];
            if (!(i.r0_lo > 0.0) || !(i.r0_hi >= i.r0_lo) || !(i.z_lo_m > 0.0) || !(i.z_hi_m >= i.z_lo_m))
                throw DataError(fmt::format("the 95% interval of {} is not usable: R0 [{}, {}], Z [{}, {}] m", names[k],
                                            i.r0_lo, i.r0_hi, i.z_lo_m, i.z_hi_m));
        }
    // ln x ~ N(ln sqrt(lo hi), (ln(hi/lo) / (2 x 1.96))^2): the interval is the central 95%.
    auto draw = [](double lo, double hi, Rng& rng) {
        const double mu = 0.5 * (std::log(lo) + std::log(hi)), sd = (std::log(hi) - std::log(lo)) / (2.0 * 1.959964);
        return std::exp(mu + sd * rng.normal());
    };
    std::vector<std::vector<double>> east, north;  // [draw][row]
    for (int d = 0; d < u.draws; ++d) {
        PropagationModels m = models;
        ExponentialModel* targets[4] = {&m.u, &m.v, &m.t, &m.p};
        for (int k = 0; k < 4; ++k) {
            // One stream per (seed, draw, variable): holding one variable fixed does not shift the others.
            if (!*intervals[k]) continue;
            Rng values(derive_seed(u.seed, {0x6c63 /* "lc" */, d, k}));
            const ParameterInterval& i = **intervals[k];
            targets[k]->r0 = draw(i.r0_lo, i.r0_hi, values);
            targets[k]->z_m = draw(i.z_lo_m, i.z_hi_m, values);
        }
        const LinCovResult r = plan.propagate(m);
        std::vector<double> e, n;
        for (const auto& row : r.rows) {
            e.push_back(row.sigma_east_m());
            n.push_back(row.sigma_north_m());
        }
        east.push_back(std::move(e));
        north.push_back(std::move(n));
    }
    SigmaBand band;
    band.draws = u.draws;
    const std::size_t n_rows = east.front().size();
    std::vector<double> col(static_cast<std::size_t>(u.draws));
    // Quantile by linear interpolation between order statistics (type 7).
    auto quantile = [&col](double q) {
        std::sort(col.begin(), col.end());
        const double x = q * static_cast<double>(col.size() - 1);
        const auto i = static_cast<std::size_t>(x);
        const double f = x - static_cast<double>(i);
        return i + 1 < col.size() ? col[i] + f * (col[i + 1] - col[i]) : col[i];
    };
    for (std::size_t r = 0; r < n_rows; ++r) {
        for (std::size_t d = 0; d < col.size(); ++d) col[d] = east[d][r];
        band.east_p05_m.push_back(quantile(0.05));
        band.east_p95_m.push_back(quantile(0.95));
        for (std::size_t d = 0; d < col.size(); ++d) col[d] = north[d][r];
        band.north_p05_m.push_back(quantile(0.05));
        band.north_p95_m.push_back(quantile(0.95));
    }
    return band;
}

DispersionResult compute_lincov_dispersion(const AscentSimulator& simulator, const AtmosphereField& forecast,
                                           double launch_time_s, const PropagationModels& models,
                                           const DispersionOptions& options, const LinCovOptions& lincov,
                                           const GasMassMixtureOptions& mixture) {
    LinCovResult l = lincov_dispersion(simulator, forecast, launch_time_s, models, lincov);
    DispersionResult r = dispersion_from_rows(std::move(l.rows), options, std::move(l.note));
    add_gas_mass_mixture(r, simulator, forecast, launch_time_s, models, lincov, mixture);
    r.method = "LinCov";
    return r;
}

}  // namespace bdisp::model
