#pragma once
// Faster serial N_Vector kernels for IDA's hottest operations. SUNDIALS' serial weighted
// norms sum in one dependent chain (one add per FP-add latency) and its linear combination
// of more than two vectors makes one pass over memory per vector; on the busbar models these
// two were a third of the run time. The replacements compute the same quantities (sums
// reordered: equal to round-off) in one pass with independent partial sums.
#include <sundials/sundials_nvector.h>

namespace pcsim {

// Installs the kernels on v's operation table; clones made afterwards (IDA's work vectors)
// inherit them. v must be a serial vector.
void use_fast_nvector_ops(N_Vector v);

namespace fast_nvector {
double wrms_norm(N_Vector x, N_Vector w);
double wrms_norm_mask(N_Vector x, N_Vector w, N_Vector id);
int linear_combination(int nvec, double* c, N_Vector* X, N_Vector z);
}  // namespace fast_nvector

}  // namespace pcsim
