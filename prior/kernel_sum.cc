// The portable build of SumKernels, the run-time choice of instruction set, and the block layout.
#define LEGTRACK_KERNEL_NAMESPACE portable
#include "prior/kernel_sum_impl.inc"
#undef LEGTRACK_KERNEL_NAMESPACE

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <utility>

#include "core/enum_names.h"
#include "core/error.h"

namespace legtrack::internal {

#if defined(LEGTRACK_HAVE_AVX2_KERNEL)
namespace avx2 {
void SumKernels(const KernelBlockLayout& layout, const double* x, bool cull, bool want_shift,
                KernelSumResult* result);
}
#endif

namespace {
constexpr EnumName<KernelInstructionSet> kKernelInstructionSetNames[] = {{KernelInstructionSet::kPortable, "portable"},
                                                                         {KernelInstructionSet::kAvx2, "avx2"}};
}  // namespace

const char* KernelInstructionSetToString(KernelInstructionSet set) { return EnumToName(kKernelInstructionSetNames, set); }

KernelInstructionSet StringToKernelInstructionSet(const std::string& name, const std::string& where) {
  return EnumFromName(kKernelInstructionSetNames, name, where, "kernel instruction set");
}

bool KernelInstructionSetAvailable(KernelInstructionSet set) {
  if (set == KernelInstructionSet::kPortable) return true;
#if defined(LEGTRACK_HAVE_AVX2_KERNEL)
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

KernelInstructionSet BestKernelInstructionSet() {
  static const KernelInstructionSet best = KernelInstructionSetAvailable(KernelInstructionSet::kAvx2)
                                               ? KernelInstructionSet::kAvx2
                                               : KernelInstructionSet::kPortable;
  return best;
}

void SumKernelsWith(KernelInstructionSet set, const KernelBlockLayout& layout, const double* x, bool cull,
                    bool want_shift, KernelSumResult* result) {
#if defined(LEGTRACK_HAVE_AVX2_KERNEL)
  if (set == KernelInstructionSet::kAvx2) return avx2::SumKernels(layout, x, cull, want_shift, result);
#endif
  LEGTRACK_CHECK(set == KernelInstructionSet::kPortable) << KernelInstructionSetToString(set) << " not built";
  portable::SumKernels(layout, x, cull, want_shift, result);
}

void SumKernels(const KernelBlockLayout& layout, const double* x, bool cull, bool want_shift,
                KernelSumResult* result) {
  using Function = void (*)(const KernelBlockLayout&, const double*, bool, bool, KernelSumResult*);
  static const Function function = [] {
#if defined(LEGTRACK_HAVE_AVX2_KERNEL)
    if (BestKernelInstructionSet() == KernelInstructionSet::kAvx2) return static_cast<Function>(&avx2::SumKernels);
#endif
    return static_cast<Function>(&portable::SumKernels);
  }();
  function(layout, x, cull, want_shift, result);
}

KernelBlocks::KernelBlocks(const double* samples, int d, int n, double sigma, double tolerance, int block_size) {
  LEGTRACK_CHECK(d >= 1 && d <= 12 && n >= 1 && sigma > 0.0 && tolerance > 0.0 && tolerance < 1.0);
  LEGTRACK_CHECK(block_size >= kKernelChunk && block_size % kKernelChunk == 0) << block_size;
  while ((n + block_size - 1) / block_size > kMaxKernelBlocks) block_size += kKernelChunk;
  auto at = [&](int i, int k) { return samples[static_cast<int64_t>(i) * d + k]; };
  // Median split along the widest coordinate; the left part a whole number of blocks, so that
  // every block but the last is full.
  order_.resize(n);
  for (int i = 0; i < n; ++i) order_[i] = i;
  std::vector<std::pair<int, int>> stack = {{0, n}}, leaves;
  while (!stack.empty()) {
    const auto [begin, end] = stack.back();
    stack.pop_back();
    if (end - begin <= block_size) {
      leaves.emplace_back(begin, end);
      continue;
    }
    int widest = 0;
    double widest_spread = -1.0;
    for (int k = 0; k < d; ++k) {
      double lo = at(order_[begin], k), hi = lo;
      for (int i = begin; i < end; ++i) {
        lo = std::min(lo, at(order_[i], k));
        hi = std::max(hi, at(order_[i], k));
      }
      if (hi - lo > widest_spread) {
        widest_spread = hi - lo;
        widest = k;
      }
    }
    const int blocks = (end - begin + block_size - 1) / block_size;
    const int middle = begin + (blocks + 1) / 2 * block_size;
    std::nth_element(order_.begin() + begin, order_.begin() + middle, order_.begin() + end,
                     [&](int a, int b) { return at(a, widest) < at(b, widest); });
    stack.emplace_back(middle, end);  // popped second: blocks come out left to right
    stack.emplace_back(begin, middle);
  }
  const int num_blocks = static_cast<int>(leaves.size());
  const int stride = block_size;
  const size_t block_doubles = static_cast<size_t>(d + 1) * stride;
  data_.assign(block_doubles * num_blocks + 4, 0.0);
  // 32-byte aligned start (the vector loads need it; strides are multiples of 32 doubles).
  double* data = data_.data();
  while (reinterpret_cast<uintptr_t>(data) % 32 != 0) ++data;
  centre_.assign(static_cast<size_t>(d) * num_blocks, 0.0);
  radius_.resize(num_blocks);
  count_.resize(num_blocks);
  for (int b = 0; b < num_blocks; ++b) {
    const auto [begin, end] = leaves[b];
    const int count = end - begin;
    std::array<double, 12> centre{};
    for (int i = begin; i < end; ++i)
      for (int k = 0; k < d; ++k) centre[k] += at(order_[i], k);
    for (int k = 0; k < d; ++k) centre[k] /= count;
    double* rows = data + b * block_doubles;
    double radius2 = 0.0;
    for (int slot = 0; slot < stride; ++slot) {
      if (slot >= count) {
        rows[slot] = 1e300;  // a padding slot: far from every query, y = 0
        continue;
      }
      double y2 = 0.0;
      for (int k = 0; k < d; ++k) {
        const double y = at(order_[begin + slot], k) - centre[k];
        rows[(k + 1) * stride + slot] = y;
        y2 += y * y;
      }
      rows[slot] = y2;
      radius2 = std::max(radius2, y2);
    }
    for (int k = 0; k < d; ++k) centre_[static_cast<size_t>(k) * num_blocks + b] = centre[k];
    // Padded by a relative 1e-12 so that rounding cannot make the ball miss a sample.
    radius_[b] = std::sqrt(radius2) * (1.0 + 1e-12) + 1e-300;
    count_[b] = count;
  }
  layout_.d = d;
  layout_.num_blocks = num_blocks;
  layout_.stride = stride;
  layout_.data = data;
  layout_.centre = centre_.data();
  layout_.radius = radius_.data();
  layout_.count = count_.data();
  layout_.inverse_two_sigma2 = 1.0 / (2.0 * sigma * sigma);
  layout_.tolerance = tolerance;
}

}  // namespace legtrack::internal
