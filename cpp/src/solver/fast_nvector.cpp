#include "pcsim/solver/fast_nvector.hpp"

#include <cmath>
#include <vector>

#include <nvector/nvector_serial.h>

namespace pcsim {
namespace fast_nvector {

namespace {
// sum_i (x_i w_i)^2 [id_i > 0] with four independent partial sums
template <bool Masked>
double wsqr_sum(const double* x, const double* w, const double* id, sunindextype n) {
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  sunindextype i = 0;
  for (; i + 4 <= n; i += 4) {
    double a0 = x[i] * w[i], a1 = x[i + 1] * w[i + 1];
    double a2 = x[i + 2] * w[i + 2], a3 = x[i + 3] * w[i + 3];
    if (Masked) {
      a0 = id[i] > 0 ? a0 : 0.0, a1 = id[i + 1] > 0 ? a1 : 0.0;
      a2 = id[i + 2] > 0 ? a2 : 0.0, a3 = id[i + 3] > 0 ? a3 : 0.0;
    }
    s0 += a0 * a0, s1 += a1 * a1, s2 += a2 * a2, s3 += a3 * a3;
  }
  for (; i < n; ++i) {
    const double a = (!Masked || id[i] > 0) ? x[i] * w[i] : 0.0;
    s0 += a * a;
  }
  return (s0 + s1) + (s2 + s3);
}

// max_i |x_i w_i| [id_i > 0]; four independent maxima so that the loop vectorises
template <bool Masked>
double wabs_max(const double* x, const double* w, const double* id, sunindextype n) {
  double m0 = 0, m1 = 0, m2 = 0, m3 = 0;
  double bad = 0;  // 0 unless an entry is NaN or infinite (which a comparison would drop)
  sunindextype i = 0;
  for (; i + 4 <= n; i += 4) {
    double a0 = std::abs(x[i] * w[i]), a1 = std::abs(x[i + 1] * w[i + 1]);
    double a2 = std::abs(x[i + 2] * w[i + 2]), a3 = std::abs(x[i + 3] * w[i + 3]);
    if (Masked) {
      a0 = id[i] > 0 ? a0 : 0.0, a1 = id[i + 1] > 0 ? a1 : 0.0;
      a2 = id[i + 2] > 0 ? a2 : 0.0, a3 = id[i + 3] > 0 ? a3 : 0.0;
    }
    m0 = a0 > m0 ? a0 : m0, m1 = a1 > m1 ? a1 : m1;
    m2 = a2 > m2 ? a2 : m2, m3 = a3 > m3 ? a3 : m3;
    bad += (a0 + a1 + a2 + a3) * 0.0;
  }
  for (; i < n; ++i) {
    const double a = (!Masked || id[i] > 0) ? std::abs(x[i] * w[i]) : 0.0;
    m0 = a > m0 ? a : m0;
    bad += a * 0.0;
  }
  // a NaN entry must not vanish from the norm: IDA then rejects the step, as with its own
  return std::max(std::max(m0, m1), std::max(m2, m3)) + bad;
}

template <int K>
void combine(const double* c, double* const* x, double* z, sunindextype n) {
  for (sunindextype i = 0; i < n; ++i) {
    double s = c[0] * x[0][i];
    for (int k = 1; k < K; ++k) s += c[k] * x[k][i];
    z[i] = s;  // z may be one of the x: each entry is read before it is written
  }
}
}  // namespace

double wrms_norm(N_Vector x, N_Vector w) {
  const sunindextype n = NV_LENGTH_S(x);
  return std::sqrt(wsqr_sum<false>(NV_DATA_S(x), NV_DATA_S(w), nullptr, n) /
                   static_cast<double>(n));
}

double wrms_norm_mask(N_Vector x, N_Vector w, N_Vector id) {
  const sunindextype n = NV_LENGTH_S(x);
  return std::sqrt(wsqr_sum<true>(NV_DATA_S(x), NV_DATA_S(w), NV_DATA_S(id), n) /
                   static_cast<double>(n));
}

namespace {
thread_local const std::vector<sunindextype>* t_blocks = nullptr;

// max over blocks b of sqrt(sum_{i in b} (x_i w_i)^2 [id_i > 0] / |b|)
template <bool Masked>
double block_norm(N_Vector x, N_Vector w, N_Vector id) {
  const sunindextype n = NV_LENGTH_S(x);
  const std::vector<sunindextype>* b = t_blocks;
  if (!b || b->empty() || b->back() != n)  // no table for this length: one block
    return std::sqrt(
        wsqr_sum<Masked>(NV_DATA_S(x), NV_DATA_S(w), Masked ? NV_DATA_S(id) : nullptr, n) /
        static_cast<double>(n));
  const double *xd = NV_DATA_S(x), *wd = NV_DATA_S(w), *idd = Masked ? NV_DATA_S(id) : nullptr;
  double m = 0, bad = 0;
  sunindextype lo = 0;
  for (sunindextype hi : *b) {
    const double s = wsqr_sum<Masked>(xd + lo, wd + lo, Masked ? idd + lo : nullptr, hi - lo) /
                     static_cast<double>(hi - lo);
    m = s > m ? s : m;
    bad += s * 0.0;  // NaN or infinity must not be dropped by the comparison
    lo = hi;
  }
  return std::sqrt(m) + bad;
}
}  // namespace

const std::vector<sunindextype>* set_norm_blocks(const std::vector<sunindextype>* ends) {
  const std::vector<sunindextype>* previous = t_blocks;
  t_blocks = ends;
  return previous;
}
double wblock_norm(N_Vector x, N_Vector w) { return block_norm<false>(x, w, nullptr); }
double wblock_norm_mask(N_Vector x, N_Vector w, N_Vector id) {
  return block_norm<true>(x, w, id);
}

double wmax_norm(N_Vector x, N_Vector w) {
  return wabs_max<false>(NV_DATA_S(x), NV_DATA_S(w), nullptr, NV_LENGTH_S(x));
}

double wmax_norm_mask(N_Vector x, N_Vector w, N_Vector id) {
  return wabs_max<true>(NV_DATA_S(x), NV_DATA_S(w), NV_DATA_S(id), NV_LENGTH_S(x));
}

int linear_combination(int nvec, double* c, N_Vector* X, N_Vector z) {
  constexpr int kMax = 8;
  if (nvec < 1) return -1;
  if (nvec > kMax) return N_VLinearCombination_Serial(nvec, c, X, z);
  double* x[kMax];
  for (int k = 0; k < nvec; ++k) x[k] = NV_DATA_S(X[k]);
  const sunindextype n = NV_LENGTH_S(z);
  double* zd = NV_DATA_S(z);
  switch (nvec) {
    case 1: combine<1>(c, x, zd, n); break;
    case 2: combine<2>(c, x, zd, n); break;
    case 3: combine<3>(c, x, zd, n); break;
    case 4: combine<4>(c, x, zd, n); break;
    case 5: combine<5>(c, x, zd, n); break;
    case 6: combine<6>(c, x, zd, n); break;
    case 7: combine<7>(c, x, zd, n); break;
    default: combine<8>(c, x, zd, n); break;
  }
  return 0;
}

void linear_sum(double a, N_Vector x, double b, N_Vector y, N_Vector z) {
  const sunindextype n = NV_LENGTH_S(z);
  const double *xd = NV_DATA_S(x), *yd = NV_DATA_S(y);
  double* zd = NV_DATA_S(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
}

void scale(double c, N_Vector x, N_Vector z) {
  const sunindextype n = NV_LENGTH_S(z);
  const double* xd = NV_DATA_S(x);
  double* zd = NV_DATA_S(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
}

void constant(double c, N_Vector z) {
  const sunindextype n = NV_LENGTH_S(z);
  double* zd = NV_DATA_S(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = c;
}

int linear_sum_vector_array(int nvec, double a, N_Vector* X, double b, N_Vector* Y,
                            N_Vector* Z) {
  for (int k = 0; k < nvec; ++k) linear_sum(a, X[k], b, Y[k], Z[k]);
  return 0;
}

int scale_vector_array(int nvec, double* c, N_Vector* X, N_Vector* Z) {
  for (int k = 0; k < nvec; ++k) scale(c[k], X[k], Z[k]);
  return 0;
}

namespace {
// the vector-array forms of the norms (IDA 6.4 does not call them; installed so that no
// path measures with the other norm)
template <double (*Norm)(N_Vector, N_Vector)>
int norm_vector_array(int nvec, N_Vector* X, N_Vector* W, double* nrm) {
  for (int k = 0; k < nvec; ++k) nrm[k] = Norm(X[k], W[k]);
  return 0;
}
template <double (*Norm)(N_Vector, N_Vector, N_Vector)>
int norm_mask_vector_array(int nvec, N_Vector* X, N_Vector* W, N_Vector id, double* nrm) {
  for (int k = 0; k < nvec; ++k) nrm[k] = Norm(X[k], W[k], id);
  return 0;
}
}  // namespace

}  // namespace fast_nvector

void use_fast_nvector_ops(N_Vector v, ErrorNorm norm) {
  using namespace fast_nvector;
  const bool max = norm == ErrorNorm::kMax, block = norm == ErrorNorm::kBlock;
  v->ops->nvwrmsnorm = max ? wmax_norm : block ? wblock_norm : wrms_norm;
  v->ops->nvwrmsnormmask = max ? wmax_norm_mask : block ? wblock_norm_mask : wrms_norm_mask;
  if (v->ops->nvwrmsnormvectorarray)
    v->ops->nvwrmsnormvectorarray = max     ? norm_vector_array<wmax_norm>
                                    : block ? norm_vector_array<wblock_norm>
                                            : norm_vector_array<wrms_norm>;
  if (v->ops->nvwrmsnormmaskvectorarray)
    v->ops->nvwrmsnormmaskvectorarray = max     ? norm_mask_vector_array<wmax_norm_mask>
                                        : block ? norm_mask_vector_array<wblock_norm_mask>
                                                : norm_mask_vector_array<wrms_norm_mask>;
  v->ops->nvlinearcombination = fast_nvector::linear_combination;
  v->ops->nvlinearsum = fast_nvector::linear_sum;
  v->ops->nvscale = fast_nvector::scale;
  v->ops->nvconst = fast_nvector::constant;
  if (v->ops->nvlinearsumvectorarray)  // fused operations enabled
    v->ops->nvlinearsumvectorarray = fast_nvector::linear_sum_vector_array;
  if (v->ops->nvscalevectorarray) v->ops->nvscalevectorarray = fast_nvector::scale_vector_array;
}

}  // namespace pcsim
