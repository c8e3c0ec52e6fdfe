// pcsim's replacement N_Vector kernels against SUNDIALS' own serial operations (the second
// implementation): weighted RMS, max and block norms with and without a mask, linear combinations of 1..10
// vectors (10 takes the library fallback), linear sums, scalings, constants and their
// vector-array forms, with the result aliasing an input as IDA does, on a length that is
// not a multiple of the unrolling.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

#include "check.hpp"
#include "pcsim/solver/fast_nvector.hpp"

using namespace pcsim;

int main() {
  SUNContext ctx;
  SUNContext_Create(nullptr, &ctx);
  const sunindextype n = 1003;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto random_vector = [&]() {
    N_Vector v = N_VNew_Serial(n, ctx);
    for (sunindextype i = 0; i < n; ++i) NV_Ith_S(v, i) = u(rng) * std::pow(10.0, 3 * u(rng));
    return v;
  };
  N_Vector x = random_vector(), w = random_vector(), id = N_VNew_Serial(n, ctx);
  for (sunindextype i = 0; i < n; ++i) {
    NV_Ith_S(w, i) = std::abs(NV_Ith_S(w, i));
    NV_Ith_S(id, i) = (i % 3 == 0) ? 0.0 : 1.0;
  }
  CHECK_CLOSE(fast_nvector::wrms_norm(x, w), N_VWrmsNorm_Serial(x, w), 1e-14, "wrms norm");
  CHECK_CLOSE(fast_nvector::wrms_norm_mask(x, w, id), N_VWrmsNormMask_Serial(x, w, id), 1e-14,
              "masked wrms norm");
  // the weighted max norm against SUNDIALS' max norm of the product x .* w (exact: no sums)
  {
    N_Vector xw = N_VNew_Serial(n, ctx);
    N_VProd_Serial(x, w, xw);
    CHECK(fast_nvector::wmax_norm(x, w) == N_VMaxNorm_Serial(xw), "weighted max norm");
    for (sunindextype i = 0; i < n; ++i)
      if (NV_Ith_S(id, i) == 0.0) NV_Ith_S(xw, i) = 0.0;
    CHECK(fast_nvector::wmax_norm_mask(x, w, id) == N_VMaxNorm_Serial(xw), "masked max norm");
    // the largest entry where the mask is 0 does not count; NaN and infinity are not lost
    N_Vector big = N_VClone(x);
    N_VScale_Serial(1.0, x, big);
    NV_Ith_S(big, 3) = 1e300;  // id[3] = 0
    CHECK(fast_nvector::wmax_norm_mask(big, w, id) == N_VMaxNorm_Serial(xw), "masked entry");
    for (sunindextype at : {sunindextype(5), n - 1}) {  // in the unrolled loop and the tail
      N_VScale_Serial(1.0, x, big);
      NV_Ith_S(big, at) = NAN;
      CHECK(std::isnan(fast_nvector::wmax_norm(big, w)), "NaN at %ld propagates", long(at));
      NV_Ith_S(big, at) = INFINITY;
      CHECK(!std::isfinite(fast_nvector::wmax_norm(big, w)), "infinity at %ld", long(at));
    }
    N_VDestroy(big), N_VDestroy(xw);
  }
  // the block norm: the largest RMS over the blocks of the thread's table, against the
  // direct sums; without a table (or for another length) the plain RMS
  {
    CHECK_CLOSE(fast_nvector::wblock_norm(x, w), N_VWrmsNorm_Serial(x, w), 1e-14,
                "block norm without a table");
    const std::vector<sunindextype> ends = {1, 64, 65, 500, n};  // uneven, one of length 1
    fast_nvector::set_norm_blocks(&ends);
    double want = 0, want_mask = 0;
    sunindextype lo = 0;
    for (sunindextype hi : ends) {
      double s = 0, sm = 0;
      for (sunindextype i = lo; i < hi; ++i) {
        const double a = NV_Ith_S(x, i) * NV_Ith_S(w, i);
        s += a * a;
        if (NV_Ith_S(id, i) > 0) sm += a * a;
      }
      want = std::max(want, s / (hi - lo)), want_mask = std::max(want_mask, sm / (hi - lo));
      lo = hi;
    }
    CHECK_CLOSE(fast_nvector::wblock_norm(x, w), std::sqrt(want), 1e-14, "block norm");
    CHECK_CLOSE(fast_nvector::wblock_norm_mask(x, w, id), std::sqrt(want_mask), 1e-14,
                "masked block norm");
    // a block at rest does not lower the norm: it is the same with 10x the quiet unknowns
    N_Vector xl = N_VNew_Serial(10 * n, ctx), wl = N_VNew_Serial(10 * n, ctx);
    N_VConst_Serial(0.0, xl), N_VConst_Serial(1.0, wl);
    for (sunindextype i = 0; i < n; ++i)
      NV_Ith_S(xl, i) = NV_Ith_S(x, i), NV_Ith_S(wl, i) = NV_Ith_S(w, i);
    std::vector<sunindextype> ends_l = ends;
    for (sunindextype e = 2 * n; e <= 10 * n; e += n) ends_l.push_back(e);
    fast_nvector::set_norm_blocks(&ends_l);
    CHECK_CLOSE(fast_nvector::wblock_norm(xl, wl), std::sqrt(want), 1e-14,
                "block norm with quiet blocks added");
    N_Vector big = N_VClone(x);
    N_VScale_Serial(1.0, x, big);
    NV_Ith_S(big, 70) = NAN;
    fast_nvector::set_norm_blocks(&ends);
    CHECK(std::isnan(fast_nvector::wblock_norm(big, w)), "NaN propagates through the blocks");
    fast_nvector::set_norm_blocks(nullptr);
    N_VDestroy(big), N_VDestroy(xl), N_VDestroy(wl);
  }
  N_VConst(0.0, id);
  CHECK(fast_nvector::wrms_norm_mask(x, w, id) == 0.0, "all masked out");
  CHECK(fast_nvector::wmax_norm_mask(x, w, id) == 0.0, "all masked out (max)");

  for (int nvec = 1; nvec <= 10; ++nvec) {
    std::vector<N_Vector> X;
    std::vector<double> c;
    for (int k = 0; k < nvec; ++k) X.push_back(random_vector()), c.push_back(u(rng));
    N_Vector ref = N_VNew_Serial(n, ctx), z = N_VNew_Serial(n, ctx);
    N_VLinearCombination_Serial(nvec, c.data(), X.data(), ref);
    CHECK(fast_nvector::linear_combination(nvec, c.data(), X.data(), z) == 0, "return code");
    double err = 0, scale = 0;
    for (sunindextype i = 0; i < n; ++i) {
      err = std::max(err, std::abs(NV_Ith_S(z, i) - NV_Ith_S(ref, i)));
      scale = std::max(scale, std::abs(NV_Ith_S(ref, i)));
    }
    CHECK(err <= 1e-14 * scale, "linear combination of %d vectors: error %g of %g", nvec, err,
          scale);
    // in place: z = X[0] as IDA uses it (all nvec); z = X[last] too for pcsim's own kernels
    // (nvec <= 8; SUNDIALS' fallback supports only X[0])
    for (int alias : {0, nvec - 1}) {
      if (alias > 0 && nvec > 8) continue;
      std::vector<N_Vector> Y;
      for (N_Vector v : X) Y.push_back(N_VClone(v)), N_VScale(1.0, v, Y.back());
      fast_nvector::linear_combination(nvec, c.data(), Y.data(), Y[alias]);
      err = 0;
      for (sunindextype i = 0; i < n; ++i)
        err = std::max(err, std::abs(NV_Ith_S(Y[alias], i) - NV_Ith_S(ref, i)));
      CHECK(err <= 1e-14 * scale, "combination of %d vectors into X[%d]: error %g", nvec,
            alias, err);
      for (N_Vector v : Y) N_VDestroy(v);
    }
    for (N_Vector v : X) N_VDestroy(v);
    N_VDestroy(ref), N_VDestroy(z);
  }
  // linear sums, scalings and constants, in place too, single and as vector arrays
  auto max_diff = [&](N_Vector a, N_Vector b) {
    double e = 0;
    for (sunindextype i = 0; i < n; ++i) e = std::max(e, std::abs(NV_Ith_S(a, i) - NV_Ith_S(b, i)));
    return e;
  };
  {
    N_Vector a = random_vector(), b = random_vector(), ref = N_VNew_Serial(n, ctx);
    N_Vector z = N_VNew_Serial(n, ctx);
    const double ca = u(rng), cb = u(rng);
    N_VLinearSum_Serial(ca, a, cb, b, ref);
    fast_nvector::linear_sum(ca, a, cb, b, z);
    CHECK(max_diff(z, ref) <= 1e-15 * N_VMaxNorm_Serial(ref), "linear sum");
    N_VScale_Serial(1.0, b, z);
    fast_nvector::linear_sum(ca, a, cb, z, z);  // into y
    CHECK(max_diff(z, ref) <= 1e-15 * N_VMaxNorm_Serial(ref), "linear sum into y");
    N_VScale_Serial(1.0, a, z);
    fast_nvector::linear_sum(ca, z, cb, b, z);  // into x
    CHECK(max_diff(z, ref) <= 1e-15 * N_VMaxNorm_Serial(ref), "linear sum into x");
    N_VScale_Serial(ca, a, ref);
    N_VScale_Serial(1.0, a, z);
    fast_nvector::scale(ca, z, z);
    CHECK(max_diff(z, ref) == 0.0, "scale in place");
    fast_nvector::constant(ca, z);
    N_VConst_Serial(ca, ref);
    CHECK(max_diff(z, ref) == 0.0, "constant");
    N_Vector X[3] = {random_vector(), random_vector(), random_vector()};
    N_Vector Y[3] = {random_vector(), random_vector(), random_vector()};
    N_Vector R[3] = {N_VNew_Serial(n, ctx), N_VNew_Serial(n, ctx), N_VNew_Serial(n, ctx)};
    N_Vector Z[3] = {N_VNew_Serial(n, ctx), N_VNew_Serial(n, ctx), N_VNew_Serial(n, ctx)};
    double c3[3] = {u(rng), u(rng), u(rng)};
    N_VLinearSumVectorArray_Serial(3, ca, X, cb, Y, R);
    CHECK(fast_nvector::linear_sum_vector_array(3, ca, X, cb, Y, Z) == 0, "return code");
    for (int k = 0; k < 3; ++k)
      CHECK(max_diff(Z[k], R[k]) <= 1e-15 * N_VMaxNorm_Serial(R[k]), "linear sum array %d", k);
    N_VScaleVectorArray_Serial(3, c3, X, R);
    CHECK(fast_nvector::scale_vector_array(3, c3, X, Z) == 0, "return code");
    for (int k = 0; k < 3; ++k) CHECK(max_diff(Z[k], R[k]) == 0.0, "scale array %d", k);
    for (int k = 0; k < 3; ++k) N_VDestroy(X[k]), N_VDestroy(Y[k]), N_VDestroy(R[k]), N_VDestroy(Z[k]);
    N_VDestroy(a), N_VDestroy(b), N_VDestroy(ref), N_VDestroy(z);
  }

  // installed on a vector, inherited by its clones
  use_fast_nvector_ops(x);
  N_Vector y = N_VClone(x);
  CHECK(y->ops->nvwrmsnorm == fast_nvector::wrms_norm, "clone inherits the kernels");
  CHECK(y->ops->nvlinearcombination == fast_nvector::linear_combination, "clone inherits");
  CHECK(y->ops->nvlinearsum == fast_nvector::linear_sum, "clone inherits");
  CHECK(y->ops->nvscalevectorarray == nullptr, "fused ops stay off unless enabled");
  N_VEnableFusedOps_Serial(x, SUNTRUE);
  use_fast_nvector_ops(x);
  CHECK(x->ops->nvscalevectorarray == fast_nvector::scale_vector_array, "fused: replaced");
  // the max norm replaces every weighted norm IDA could call
  use_fast_nvector_ops(x, ErrorNorm::kMax);
  CHECK(x->ops->nvwrmsnorm == fast_nvector::wmax_norm, "max norm installed");
  CHECK(x->ops->nvwrmsnormmask == fast_nvector::wmax_norm_mask, "masked max norm installed");
  {
    N_Vector X2[2] = {N_VClone(x), N_VClone(x)}, W2[2] = {w, w};
    N_VScale_Serial(1.0, w, X2[0]), N_VScale_Serial(-2.0, w, X2[1]);
    double nrm[2];
    x->ops->nvwrmsnormvectorarray(2, X2, W2, nrm);
    CHECK(nrm[0] == fast_nvector::wmax_norm(X2[0], w) &&
              nrm[1] == fast_nvector::wmax_norm(X2[1], w),
          "vector-array norm is the max norm");
    N_VDestroy(X2[0]), N_VDestroy(X2[1]);
  }
  N_VDestroy(y), N_VDestroy(x), N_VDestroy(w), N_VDestroy(id);
  SUNContext_Free(&ctx);
  return pcsim_report("test_fast_nvector");
}
