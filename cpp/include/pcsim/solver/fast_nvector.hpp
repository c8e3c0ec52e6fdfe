#pragma once
// Faster serial N_Vector kernels for IDA's hottest operations. SUNDIALS' serial weighted
// norms sum in one dependent chain (one add per FP-add latency), its linear combination of
// more than two vectors makes one pass over memory per vector, and Debian's build of its
// linear sums and scalings is not vectorised (14-20 instructions per entry, measured with
// callgrind); on the busbar models these were over half of the run time. The replacements
// compute the same quantities (sums reordered: equal to round-off) in one vectorisable
// pass.
#include <vector>

#include <sundials/sundials_nvector.h>

namespace pcsim {

// The norm IDA measures every error and Newton update with (its error test, Newton's
// convergence test, step and order selection all call the vector's weighted norm).
// kRms: SUNDIALS' weighted RMS, sqrt(sum (x_i w_i)^2 / n). kMax: max_i |x_i w_i|, so that
// every unknown's estimate stays within its own tolerance 1 / w_i whatever the number of
// other unknowns. kBlock: the largest RMS over blocks of unknowns (set_norm_blocks).
// See SolverOptions::error_norm.
enum class ErrorNorm { kRms, kMax, kBlock };

// Installs the kernels on v's operation table; clones made afterwards (IDA's work vectors)
// inherit them. v must be a serial vector.
void use_fast_nvector_ops(N_Vector v, ErrorNorm norm = ErrorNorm::kRms);

namespace fast_nvector {
double wrms_norm(N_Vector x, N_Vector w);
double wrms_norm_mask(N_Vector x, N_Vector w, N_Vector id);
double wmax_norm(N_Vector x, N_Vector w);
double wmax_norm_mask(N_Vector x, N_Vector w, N_Vector id);
// Block ends (increasing, the last = the vector length) of the block norm on this thread;
// nullptr or another length: one block (the plain RMS). The caller keeps the table alive.
// Returns the previous table (to restore it: runs may nest on one thread).
const std::vector<sunindextype>* set_norm_blocks(const std::vector<sunindextype>* ends);
double wblock_norm(N_Vector x, N_Vector w);
double wblock_norm_mask(N_Vector x, N_Vector w, N_Vector id);
int linear_combination(int nvec, double* c, N_Vector* X, N_Vector z);
void linear_sum(double a, N_Vector x, double b, N_Vector y, N_Vector z);
void scale(double c, N_Vector x, N_Vector z);
void constant(double c, N_Vector z);
int linear_sum_vector_array(int nvec, double a, N_Vector* X, double b, N_Vector* Y,
                            N_Vector* Z);
int scale_vector_array(int nvec, double* c, N_Vector* X, N_Vector* Z);
}  // namespace fast_nvector

}  // namespace pcsim
