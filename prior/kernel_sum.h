// The inner loop of the Parzen prior (parzen_prior.h): sums of Gaussian kernels over blocks of
// samples, with whole blocks skipped under a proven bound. Plain arrays only (no Eigen), so the same
// source can be compiled for several instruction sets (kernel_sum_impl.inc); SumKernels picks the
// best one this CPU runs (AVX2 + FMA, else the portable build) once per process.
//
// Layout (KernelBlockLayout): the samples are cut into blocks of spatially close samples; block b
// stores its samples relative to its centre c_b, y_i = s_i - c_b, as (d + 1) rows of `stride`
// doubles: row 0 |y_i|^2, row 1 + k coordinate k. Unused slots (the block's samples padded to a
// multiple of kKernelChunk) have |y|^2 = 1e300 and y = 0 and weigh exp(-700) of the largest term at
// most. Squared distances are |y|^2 - 2 y.(x - c) + |x - c|^2: the values are small (y is within
// the block radius) so the rounding is about 1e-16 (r + |x - c|)^2, far below the bound below.
//
// Culling (cull = true). Every block has a bounding ball (c_b, r_b): no sample of b has an exponent
// above E_b = -max(0, |x - c_b| - r_b)^2 / (2 sigma^2). The block the query is deepest in (least
// |x - c_b| - r_b) is summed first; then the others are binned by E_b relative to the largest
// exponent found, m (bins one unit wide; the last holds everything 63 or more below m and is bounded
// by exp(-63) per sample), by a counting sort, and summed nearest bin first. Before each block
// after the first bin (E_b >= m - 1, always summed) the sum R of count_b exp(E_b) over all blocks
// not yet summed (suffix sums, no cancellation) is compared with the kernel sum A so far: once
// R <= tol A the rest is skipped. The skipped weight is then at most tol times the kept weight, so
// |log p_culled - log p| <= log(1 + tol) <= tol.
#pragma once

#include <string>
#include <vector>

namespace legtrack::internal {

// Samples per chunk of a block (the vector loops' unit); block strides are multiples of it.
inline constexpr int kKernelChunk = 64;
// The most blocks a layout may have (the per-query scratch lives on the stack: ~72 KB).
inline constexpr int kMaxKernelBlocks = 4096;

struct KernelBlockLayout {
  int d = 0;           // dimension, 1..12
  int num_blocks = 0;  // <= kMaxKernelBlocks
  int stride = 0;      // doubles per row of a block (a multiple of kKernelChunk)
  const double* data = nullptr;    // num_blocks x (d + 1) x stride, see above
  const double* centre = nullptr;  // d x num_blocks: coordinate k of every centre contiguous
  const double* radius = nullptr;  // num_blocks, padded for rounding
  const int* count = nullptr;      // samples in each block (1..stride)
  double inverse_two_sigma2 = 0.0;
  double tolerance = 1e-9;  // tol above
};

// Kernel sum of a query x: sum_i exp(e_i) = sum * exp(max_exponent), e_i = -|s_i - x|^2 / (2 sigma^2),
// and shift = sum_i exp(e_i - max_exponent) (s_i - x) (the mean-shift numerator, if wanted).
struct KernelSumResult {
  double max_exponent = 0.0;
  double sum = 0.0;
  double shift[12] = {};
  int blocks_summed = 0;  // for benchmarks and tests
};

enum class KernelInstructionSet { kPortable, kAvx2 };
// "portable", "avx2".
const char* KernelInstructionSetToString(KernelInstructionSet set);
// InputError naming `where`, listing the valid names, for another name.
KernelInstructionSet StringToKernelInstructionSet(const std::string& name,
                                                  const std::string& where = "kernel instruction set");
// Whether this build has `set` and this CPU runs it.
bool KernelInstructionSetAvailable(KernelInstructionSet set);
// The best available one (what SumKernels uses).
KernelInstructionSet BestKernelInstructionSet();

// x: d values. cull = false sums every block (exact brute force). Thread-safe, no allocation; the
// culled sum keeps ~72 KB of scratch on the stack.
void SumKernels(const KernelBlockLayout& layout, const double* x, bool cull, bool want_shift,
                KernelSumResult* result);
// The same with a given instruction set (tests compare them); `set` must be available.
void SumKernelsWith(KernelInstructionSet set, const KernelBlockLayout& layout, const double* x, bool cull,
                    bool want_shift, KernelSumResult* result);

// The samples cut into blocks: a recursive median split along the widest coordinate, into blocks of
// `block_size` samples (a multiple of kKernelChunk; the last block may hold fewer), in the order of
// the split tree so that near blocks are near in memory. The block size is raised (in steps of
// kKernelChunk) when n / block_size would exceed kMaxKernelBlocks.
class KernelBlocks {
 public:
  // samples: d x n, column-major (sample i at samples + i * d); d in 1..12, n >= 1, sigma > 0,
  // tolerance in (0, 1).
  KernelBlocks(const double* samples, int d, int n, double sigma, double tolerance, int block_size = kKernelChunk);
  KernelBlocks(const KernelBlocks&) = delete;
  KernelBlocks& operator=(const KernelBlocks&) = delete;
  const KernelBlockLayout& layout() const { return layout_; }
  // Sample indices in block order (block b holds order()[start .. start + count) for its start).
  const std::vector<int>& order() const { return order_; }

 private:
  std::vector<double> data_, centre_, radius_;
  std::vector<int> count_, order_;
  KernelBlockLayout layout_;
};

}  // namespace legtrack::internal
