#pragma once
// Forward-mode differentiation of the simulator's right-hand side (docs/dispersion.md, "The
// analytic Jacobian"): a number x carries its value and its gradient dx/dX with respect to the N
// inputs X, and each operation applies its own derivative (the chain rule), so a function written
// once for double and Dual<N> gives its value and its exact first derivatives together.
//
// At the points where a function used here is not differentiable (sqrt, cube_root and pow with an
// exponent below 1 at 0, abs at 0) the derivative taken is 0: in the simulator each of them
// multiplies a factor that vanishes there (|dT|^(1/3) dT, Ra^(1/4) (T_air - T_film), and
// sqrt(|V_z|) (T_air - T_film) at the launch), so the product's derivative is 0 and finite.

#include "core/cube_root.hpp"

#include <Eigen/Core>

#include <cmath>

namespace bdisp::model {

template <int N>
struct Dual {
    using Gradient = Eigen::Matrix<double, N, 1>;
    double v = 0.0;
    Gradient d = Gradient::Zero();

    Dual() = default;
    Dual(double value) : v(value) {}  // NOLINT(google-explicit-constructor): a constant, zero gradient
    Dual(double value, const Gradient& gradient) : v(value), d(gradient) {}
    /// The input number i of N (gradient e_i).
    static Dual input(double value, int i) {
        Dual x(value);
        x.d(i) = 1.0;
        return x;
    }

    Dual& operator+=(const Dual& b) {
        v += b.v;
        d += b.d;
        return *this;
    }
    Dual& operator-=(const Dual& b) {
        v -= b.v;
        d -= b.d;
        return *this;
    }
    Dual& operator*=(const Dual& b) {
        d = b.v * d + v * b.d;
        v *= b.v;
        return *this;
    }
    Dual& operator/=(const Dual& b) {
        // The gradient times the reciprocal (one division, not N; the value itself still divided).
        const double q = v / b.v, inverse = 1.0 / b.v;
        d = (d - q * b.d) * inverse;
        v = q;
        return *this;
    }
};

template <int N>
Dual<N> operator-(const Dual<N>& a) {
    return {-a.v, -a.d};
}
template <int N>
Dual<N> operator+(Dual<N> a, const Dual<N>& b) {
    return a += b;
}
template <int N>
Dual<N> operator-(Dual<N> a, const Dual<N>& b) {
    return a -= b;
}
template <int N>
Dual<N> operator*(Dual<N> a, const Dual<N>& b) {
    return a *= b;
}
template <int N>
Dual<N> operator/(Dual<N> a, const Dual<N>& b) {
    return a /= b;
}
template <int N>
Dual<N> operator+(Dual<N> a, double b) {
    a.v += b;
    return a;
}
template <int N>
Dual<N> operator+(double a, Dual<N> b) {
    b.v += a;
    return b;
}
template <int N>
Dual<N> operator-(Dual<N> a, double b) {
    a.v -= b;
    return a;
}
template <int N>
Dual<N> operator-(double a, const Dual<N>& b) {
    return {a - b.v, -b.d};
}
template <int N>
Dual<N> operator*(Dual<N> a, double b) {
    a.v *= b;
    a.d *= b;
    return a;
}
template <int N>
Dual<N> operator*(double a, Dual<N> b) {
    b.v *= a;
    b.d *= a;
    return b;
}
template <int N>
Dual<N> operator/(Dual<N> a, double b) {
    a.v /= b;
    a.d *= 1.0 / b;
    return a;
}
template <int N>
Dual<N> operator/(double a, const Dual<N>& b) {
    const double q = a / b.v;
    return {q, (-q / b.v) * b.d};
}

// Comparisons on the value (the branches of the right-hand side).
template <int N>
bool operator<(const Dual<N>& a, const Dual<N>& b) {
    return a.v < b.v;
}
template <int N>
bool operator>(const Dual<N>& a, const Dual<N>& b) {
    return a.v > b.v;
}
template <int N>
bool operator<=(const Dual<N>& a, const Dual<N>& b) {
    return a.v <= b.v;
}
template <int N>
bool operator>=(const Dual<N>& a, const Dual<N>& b) {
    return a.v >= b.v;
}
template <int N>
bool operator<(const Dual<N>& a, double b) {
    return a.v < b;
}
template <int N>
bool operator>(const Dual<N>& a, double b) {
    return a.v > b;
}
template <int N>
bool operator<=(const Dual<N>& a, double b) {
    return a.v <= b;
}
template <int N>
bool operator>=(const Dual<N>& a, double b) {
    return a.v >= b;
}

template <int N>
bool operator<(double a, const Dual<N>& b) {
    return a < b.v;
}
template <int N>
bool operator>(double a, const Dual<N>& b) {
    return a > b.v;
}

/// f(a) with f'(a) given: the chain rule.
template <int N>
Dual<N> chain(const Dual<N>& a, double f, double df) {
    return {f, df * a.d};
}

template <int N>
Dual<N> sqrt(const Dual<N>& a) {
    const double s = std::sqrt(a.v);
    return chain(a, s, a.v > 0.0 ? 0.5 / s : 0.0);
}
template <int N>
Dual<N> cube_root(const Dual<N>& a) {
    const double c = bdisp::cube_root(a.v);
    return chain(a, c, a.v != 0.0 ? c / (3.0 * a.v) : 0.0);
}
template <int N>
Dual<N> pow(const Dual<N>& a, double e) {
    const double p = std::pow(a.v, e);
    return chain(a, p, a.v != 0.0 ? e * p / a.v : (e >= 1.0 ? (e == 1.0 ? 1.0 : 0.0) : 0.0));
}
template <int N>
Dual<N> exp(const Dual<N>& a) {
    const double e = std::exp(a.v);
    return chain(a, e, e);
}
template <int N>
Dual<N> sin(const Dual<N>& a) {
    return chain(a, std::sin(a.v), std::cos(a.v));
}
template <int N>
Dual<N> cos(const Dual<N>& a) {
    return chain(a, std::cos(a.v), -std::sin(a.v));
}
template <int N>
Dual<N> acos(const Dual<N>& a) {
    return chain(a, std::acos(a.v), -1.0 / std::sqrt(1.0 - a.v * a.v));
}
template <int N>
Dual<N> abs(const Dual<N>& a) {
    return chain(a, std::abs(a.v), a.v > 0.0 ? 1.0 : (a.v < 0.0 ? -1.0 : 0.0));
}

/// The value of a double or a Dual.
inline double value_of(double x) noexcept { return x; }
template <int N>
double value_of(const Dual<N>& x) noexcept {
    return x.v;
}

}  // namespace bdisp::model
