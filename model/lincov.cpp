#include "model/lincov.hpp"

#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "core/random.hpp"
#include "model/gas_mass_mixture.hpp"
#include "model/monte_carlo.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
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
    // this^-1 b: the error block is diagonal, the physical one by LU with partial pivoting (the
    // substitutions written out: Eigen's blocked triangular solve packs its operands, which for 7 x 7
    // costs more than the arithmetic).
    Triangular solve(const Triangular& b) const {
        Triangular r;
        r.d = b.d.cwiseQuotient(d);
        const Eigen::PartialPivLU<Eigen::Matrix<double, n_x, n_x>> lu(xx);
        r.xx = substitute(lu, b.xx);
        r.xa = substitute(lu, Eigen::Matrix<double, n_x, n_a>(b.xa - xa * r.d.asDiagonal()));
        return r;
    }
    template <int C>
    static Eigen::Matrix<double, n_x, C> substitute(const Eigen::PartialPivLU<Eigen::Matrix<double, n_x, n_x>>& lu,
                                                    const Eigen::Matrix<double, n_x, C>& b) {
        Eigen::Matrix<double, n_x, C> x = lu.permutationP() * b;
        const auto& f = lu.matrixLU();
        for (int i = 1; i < n_x; ++i)  // L, unit lower
            for (int j = 0; j < i; ++j) x.row(i) -= f(i, j) * x.row(j);
        for (int i = n_x - 1; i >= 0; --i) {  // U
            for (int j = i + 1; j < n_x; ++j) x.row(i) -= f(i, j) * x.row(j);
            x.row(i) /= f(i, i);
        }
        return x;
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

}  // namespace

DiscreteStep discrete_step(Eigen::MatrixXd a, const std::vector<std::size_t>& gm, const std::vector<double>& length_m,
                           const Eigen::MatrixXd& stationary, double ds_m, double dt_s) {
    const StepTransition<Eigen::MatrixXd, Eigen::Dynamic> step(std::move(a), gm, length_m, ds_m, dt_s);
    return {step.phi(), step.noise(stationary)};
}

Matrix rhs_jacobian(const AscentSimulator& simulator, const AtmosphereField& atmosphere, double launch_time_s,
                    const AtmosphereSample& surface, const PhysicalState& state, double time_s, bool venting,
                    SunCache* sun) {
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

}  // namespace

LinCovPlan::LinCovPlan(const AscentSimulator& simulator, const AtmosphereField& forecast, double launch_time_s,
                       const LinCovOptions& options) {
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

    // The linearised ascent: up to float or to the first point at the design volume (the venting
    // mode's switch is not linearised), and while the balloon rises.
    std::size_t last = 0;  // one past the last point used
    bool lifted = false;
    std::string end;
    for (; last < pts.size(); ++last) {
        const auto& p = pts[last];
        if (p.volume_m3 >= b.design_volume_m3) {
            end = fmt::format(
                "the envelope reaches its design volume at {:.0f} m and vents into float above it; the "
                "venting phase is not linearised",
                p.altitude_m);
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
    m_note = fmt::format("LinCov along the nominal ascent every {} s up to {:.0f} m: {}", options.step_s,
                         pts[last - 1].altitude_m, end);
    // One sun cache for every right-hand side of the ascent: its orbital terms once per 10 min of
    // flight, not once per difference (the values are those of a fresh cache).
    SunCache sun;
    auto jac = [&](std::size_t k) {
        return lincov::rhs_jacobian(sim, forecast, launch_time_s, surface, physical_state(pts[k]), pts[k].time_s, false,
                                    &sun);
    };
    Matrix a_prev = jac(0);
    for (std::size_t k = 0; k + 1 < last; ++k) {
        const Matrix a_next = jac(k + 1);
        m_a_mid.push_back(0.5 * (a_prev + a_next));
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
    auto add_row = [&](std::size_t k) {
        const TrajectoryPoint& p = pts[k];
        if (!(p.v_up_m_s > 0.0)) return;
        std::array<Eigen::Matrix2d, 5> c;
        const Eigen::Matrix<double, 2, lincov::count> j = position_map(p);
        for (std::size_t s = 0; s < sources.size(); ++s)
            if (s != gas) c[s] = lincov::mul(lincov::mul(j, cov[s]), j.transpose());
        const Eigen::Vector2d jv = j * gas_column;
        c[gas] = jv * jv.transpose();
        if (sources.size() == 5) {
            // T and p together, the cross part shared between the T and p terms.
            const Eigen::Matrix2d cross = 0.5 * (c[4] - c[1] - c[2]);
            c[1] += cross;
            c[2] += cross;
        }
        DispersionRow r;
        r.altitude_m = p.altitude_m;
        r.time_s = p.time_s;
        r.lat_deg = p.lat_deg;
        r.lon_deg = p.lon_deg;
        r.terms = {c[0](0, 0), c[1](0, 0), c[2](0, 0), c[3](0, 0), c[0](1, 1), c[1](1, 1),
                   c[2](1, 1), c[3](1, 1), c[0](0, 1), c[1](0, 1), c[2](0, 1), c[3](0, 1)};
        out.rows.push_back(r);
    };
    add_row(0);
    for (std::size_t k = 0; k + 1 < m_last; ++k) {
        const lincov::StepTransition<Matrix, static_cast<int>(lincov::n_gm)> step(
            m_a_mid[k], gm, lengths, pts[k + 1].altitude_m - pts[k].altitude_m, pts[k + 1].time_s - pts[k].time_s);
        for (std::size_t s = 0; s < sources.size(); ++s) {
            if (s == gas) continue;
            cov[s] = step.congruence(cov[s]);
            if (!sources[s].stationary.isZero()) cov[s] += step.noise(sources[s].stationary);
        }
        gas_column = step.apply(gas_column);
        add_row(k + 1);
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
