#pragma once
// Forward-mode automatic differentiation: a value and N directional derivatives. Nesting
// (Dual<Dual<double, N>, M>) gives second derivatives, which the constraint terms of the
// multibody residual need (Phi_q^T mu differentiated again for the Jacobian).
#include <array>
#include <cmath>

namespace pcsim::ad {

template <class S, int N>
struct Dual {
  S v{};
  std::array<S, N> d{};

  Dual() = default;
  Dual(double c) : v(c) {}  // NOLINT: constants mix freely with duals
  template <class T, class = std::enable_if_t<!std::is_same_v<T, double> && std::is_same_v<T, S>>>
  Dual(const T& c) : v(c) {}  // NOLINT

  static Dual variable(const S& value, int k) {
    Dual x(value);
    x.d[k] = S(1.0);
    return x;
  }

  friend Dual operator+(const Dual& a, const Dual& b) {
    Dual r(a.v + b.v);
    for (int k = 0; k < N; ++k) r.d[k] = a.d[k] + b.d[k];
    return r;
  }
  friend Dual operator-(const Dual& a, const Dual& b) {
    Dual r(a.v - b.v);
    for (int k = 0; k < N; ++k) r.d[k] = a.d[k] - b.d[k];
    return r;
  }
  friend Dual operator-(const Dual& a) {
    Dual r(-a.v);
    for (int k = 0; k < N; ++k) r.d[k] = -a.d[k];
    return r;
  }
  friend Dual operator*(const Dual& a, const Dual& b) {
    Dual r(a.v * b.v);
    for (int k = 0; k < N; ++k) r.d[k] = a.d[k] * b.v + a.v * b.d[k];
    return r;
  }
  // a constant times a dual: the product rule's zero terms left out (the same numbers)
  friend Dual operator*(double c, const Dual& b) {
    Dual r(c * b.v);
    for (int k = 0; k < N; ++k) r.d[k] = c * b.d[k];
    return r;
  }
  friend Dual operator*(const Dual& a, double c) { return c * a; }
  friend Dual operator/(const Dual& a, const Dual& b) {
    const S inv = S(1.0) / b.v;
    Dual r(a.v * inv);
    for (int k = 0; k < N; ++k) r.d[k] = (a.d[k] - r.v * b.d[k]) * inv;
    return r;
  }
  Dual& operator+=(const Dual& b) { return *this = *this + b; }
  Dual& operator-=(const Dual& b) { return *this = *this - b; }
  Dual& operator*=(const Dual& b) { return *this = *this * b; }

  friend Dual sqrt(const Dual& a) {
    using std::sqrt;
    const S s = sqrt(a.v);
    Dual r(s);
    const S h = S(0.5) / s;
    for (int k = 0; k < N; ++k) r.d[k] = a.d[k] * h;
    return r;
  }
  friend Dual sin(const Dual& a) {
    using std::cos;
    using std::sin;
    Dual r(sin(a.v));
    const S c = cos(a.v);
    for (int k = 0; k < N; ++k) r.d[k] = a.d[k] * c;
    return r;
  }
  friend Dual cos(const Dual& a) {
    using std::cos;
    using std::sin;
    Dual r(cos(a.v));
    const S s = -sin(a.v);
    for (int k = 0; k < N; ++k) r.d[k] = a.d[k] * s;
    return r;
  }
  friend Dual tan(const Dual& a) {
    using std::tan;
    const S t = tan(a.v);
    Dual r(t);
    const S h = S(1.0) + t * t;
    for (int k = 0; k < N; ++k) r.d[k] = a.d[k] * h;
    return r;
  }
  friend Dual atan(const Dual& a) {
    using std::atan;
    Dual r(atan(a.v));
    const S h = S(1.0) / (S(1.0) + a.v * a.v);
    for (int k = 0; k < N; ++k) r.d[k] = a.d[k] * h;
    return r;
  }
  friend Dual exp(const Dual& a) {
    using std::exp;
    const S e = exp(a.v);
    Dual r(e);
    for (int k = 0; k < N; ++k) r.d[k] = a.d[k] * e;
    return r;
  }
  friend Dual tanh(const Dual& a) {
    using std::tanh;
    const S t = tanh(a.v);
    Dual r(t);
    const S h = S(1.0) - t * t;
    for (int k = 0; k < N; ++k) r.d[k] = a.d[k] * h;
    return r;
  }
};

inline double value(double x) { return x; }
template <class S, int N>
auto value(const Dual<S, N>& x) {
  return value(x.v);
}

// y += c x in place: the numbers of y = y + c * x without the temporary (a hot loop of the
// joints sums modal shapes times wide duals)
inline void add_scaled(double& y, double c, double x) { y += c * x; }
template <class S, int N>
void add_scaled(Dual<S, N>& y, double c, const Dual<S, N>& x) {
  add_scaled(y.v, c, x.v);
  for (int k = 0; k < N; ++k) add_scaled(y.d[k], c, x.d[k]);
}

}  // namespace pcsim::ad
