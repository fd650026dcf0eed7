// The AVX2 + FMA build of SumKernels (compiled with -mavx2 -mfma; called only where the CPU has both,
// see kernel_sum.cc).
#define LEGTRACK_KERNEL_AVX2 1
#define LEGTRACK_KERNEL_NAMESPACE avx2
#include "prior/kernel_sum_impl.inc"
