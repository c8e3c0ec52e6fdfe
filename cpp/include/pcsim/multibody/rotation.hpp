#pragma once
// Small-vector algebra and Euler parameters, templated on the scalar so that the same code
// serves the residual (double) and its automatic derivatives (ad::Dual).
#include <array>

namespace pcsim::mb {

template <class T>
using V3 = std::array<T, 3>;
template <class T>
using V4 = std::array<T, 4>;
template <class T>
using M3 = std::array<std::array<T, 3>, 3>;

template <class T, class U>
V3<T> cast3(const V3<U>& a) {
  return {T(a[0]), T(a[1]), T(a[2])};
}
template <class T>
V3<T> add(const V3<T>& a, const V3<T>& b) {
  return {a[0] + b[0], a[1] + b[1], a[2] + b[2]};
}
template <class T>
V3<T> sub(const V3<T>& a, const V3<T>& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
template <class T>
V3<T> scale(const T& s, const V3<T>& a) {
  return {s * a[0], s * a[1], s * a[2]};
}
template <class T>
T dot(const V3<T>& a, const V3<T>& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
template <class T>
V3<T> cross(const V3<T>& a, const V3<T>& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
template <class T>
V3<T> mul(const M3<T>& A, const V3<T>& x) {
  return {A[0][0] * x[0] + A[0][1] * x[1] + A[0][2] * x[2],
          A[1][0] * x[0] + A[1][1] * x[1] + A[1][2] * x[2],
          A[2][0] * x[0] + A[2][1] * x[1] + A[2][2] * x[2]};
}
template <class T>
V3<T> mul_t(const M3<T>& A, const V3<T>& x) {  // A^T x
  return {A[0][0] * x[0] + A[1][0] * x[1] + A[2][0] * x[2],
          A[0][1] * x[0] + A[1][1] * x[1] + A[2][1] * x[2],
          A[0][2] * x[0] + A[1][2] * x[1] + A[2][2] * x[2]};
}

// Rotation matrix (body to world) of Euler parameters p = (e0, e1, e2, e3).
// The ten distinct products are formed once and doubled by addition (exact, as the
// multiplication by 2 was): on the Jacobian's dual numbers a product costs several times a
// sum, and this is the hottest kernel of the joints (the same values, bit for bit).
template <class T>
M3<T> rotation(const V4<T>& p) {
  const T &e0 = p[0], &e1 = p[1], &e2 = p[2], &e3 = p[3];
  const T e00 = e0 * e0, e11 = e1 * e1, e22 = e2 * e2, e33 = e3 * e3;
  const T e12 = e1 * e2, e03 = e0 * e3, e13 = e1 * e3, e02 = e0 * e2, e23 = e2 * e3,
          e01 = e0 * e1;
  auto twice = [](const T& x) { return x + x; };
  M3<T> A;
  A[0] = {e00 + e11 - e22 - e33, twice(e12 - e03), twice(e13 + e02)};
  A[1] = {twice(e12 + e03), e00 - e11 + e22 - e33, twice(e23 - e01)};
  A[2] = {twice(e13 - e02), twice(e23 + e01), e00 - e11 - e22 + e33};
  return A;
}

// p' = 1/2 Lbar(p)^T w_body, with Lbar = [-e, -skew(e) + e0 I] (body-frame form).
template <class T>
V4<T> p_dot(const V4<T>& p, const V3<T>& w) {
  const T &e0 = p[0], &e1 = p[1], &e2 = p[2], &e3 = p[3];
  const T h(0.5);
  return {h * (-e1 * w[0] - e2 * w[1] - e3 * w[2]), h * (e0 * w[0] - e3 * w[1] + e2 * w[2]),
          h * (e3 * w[0] + e0 * w[1] - e1 * w[2]), h * (-e2 * w[0] + e1 * w[1] + e0 * w[2])};
}

// 1/2 Lbar(p) g for a 4-vector g: maps a gradient with respect to p to a body-frame torque-like
// 3-vector (the transpose of p_dot's map).
template <class T>
V3<T> half_L(const V4<T>& p, const V4<T>& g) {
  const T &e0 = p[0], &e1 = p[1], &e2 = p[2], &e3 = p[3];
  const T h(0.5);
  return {h * (-e1 * g[0] + e0 * g[1] + e3 * g[2] - e2 * g[3]),
          h * (-e2 * g[0] - e3 * g[1] + e0 * g[2] + e1 * g[3]),
          h * (-e3 * g[0] + e2 * g[1] - e1 * g[2] + e0 * g[3])};
}

}  // namespace pcsim::mb
