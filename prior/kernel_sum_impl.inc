// The body of SumKernels (kernel_sum.h), included once per instruction set:
//   kernel_sum.cc       the portable build (plain loops, vector exp from vector_exp.h),
//   kernel_sum_avx2.cc  LEGTRACK_KERNEL_AVX2: AVX2 + FMA intrinsics, glibc's 4-lane vector exp.
// Everything has internal linkage and uses compiler builtins instead of inline library templates,
// so the linker can never hand an AVX2-compiled copy of a shared inline function to portable code.
// The including file defines LEGTRACK_KERNEL_NAMESPACE (the namespace of its entry point).
#include <cstdint>

#include "prior/kernel_sum.h"

#if defined(LEGTRACK_KERNEL_AVX2)
#include <immintrin.h>
// glibc's libmvec (the x86_64 vector function ABI name of exp for 4 doubles, AVX2); within 4 ulp.
extern "C" __m256d _ZGVdN4v_exp(__m256d x);
#else
#include "prior/vector_exp.h"
#endif

namespace legtrack::internal::LEGTRACK_KERNEL_NAMESPACE {
namespace {

// Exponents relative to the running maximum are clamped here before exp (exp(-700) ~ 1e-304: no
// subnormals, and a clamped term adds at most 1e-304 of the largest term).
constexpr double kMinRelativeExponent = -700.0;
// Culling bins: bin j holds the blocks whose bound lies j..j+1 below the reference exponent; the
// last bin everything kBins - 1 or more below (bounded by exp(-(kBins - 1)) per sample, ~1e-27).
constexpr int kBins = 64;
constexpr double kNegativeInfinity = -__builtin_inf();

inline double Max(double a, double b) { return a > b ? a : b; }

struct State {
  double max_exponent = kNegativeInfinity;
  double sum = 0.0;
  double shift[12] = {};
};

template <int D, bool kShift>
inline void Rescale(double new_max, State* s) {
  const double f = __builtin_exp(s->max_exponent - new_max);  // 0 for the first block (-inf)
  s->sum *= f;
  if (kShift) {
    for (int k = 0; k < D; ++k) s->shift[k] *= f;
  }
  s->max_exponent = new_max;
}

#if defined(LEGTRACK_KERNEL_AVX2)

inline double HorizontalMax(__m256d v) {
  const __m128d m = _mm_max_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd(v, 1));
  return Max(_mm_cvtsd_f64(m), _mm_cvtsd_f64(_mm_unpackhi_pd(m, m)));
}

inline double HorizontalSum(__m256d v) {
  const __m128d s = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd(v, 1));
  return _mm_cvtsd_f64(_mm_add_sd(s, _mm_unpackhi_pd(s, s)));
}

// Adds the kernels of `n` slots (n a multiple of 8, <= kKernelChunk) starting at `rows` (row r at
// rows + r * stride). xb = x - centre, xx = |xb|^2.
template <int D, bool kShift>
inline void AddChunk(const double* rows, int stride, int n, const double* xb, double xx, double inverse_two_sigma2,
                     State* s) {
  alignas(32) double e[kKernelChunk];
  __m256d minus_two_x[D];
  for (int k = 0; k < D; ++k) minus_two_x[k] = _mm256_set1_pd(-2.0 * xb[k]);
  const __m256d vxx = _mm256_set1_pd(xx);
  const __m256d minus_inverse = _mm256_set1_pd(-inverse_two_sigma2);
  __m256d vmax = _mm256_set1_pd(kNegativeInfinity);
  for (int i = 0; i < n; i += 8) {
    __m256d a0 = _mm256_add_pd(_mm256_load_pd(rows + i), vxx);
    __m256d a1 = _mm256_add_pd(_mm256_load_pd(rows + i + 4), vxx);
    for (int k = 0; k < D; ++k) {
      const double* row = rows + (k + 1) * stride + i;
      a0 = _mm256_fmadd_pd(_mm256_load_pd(row), minus_two_x[k], a0);
      a1 = _mm256_fmadd_pd(_mm256_load_pd(row + 4), minus_two_x[k], a1);
    }
    a0 = _mm256_mul_pd(a0, minus_inverse);
    a1 = _mm256_mul_pd(a1, minus_inverse);
    _mm256_store_pd(e + i, a0);
    _mm256_store_pd(e + i + 4, a1);
    vmax = _mm256_max_pd(vmax, _mm256_max_pd(a0, a1));
  }
  const double chunk_max = HorizontalMax(vmax);
  if (chunk_max > s->max_exponent) Rescale<D, kShift>(chunk_max, s);
  const __m256d vm = _mm256_set1_pd(s->max_exponent);
  const __m256d lowest = _mm256_set1_pd(kMinRelativeExponent);
  __m256d wsum = _mm256_setzero_pd();
  for (int i = 0; i < n; i += 4) {
    const __m256d w = _ZGVdN4v_exp(_mm256_max_pd(_mm256_sub_pd(_mm256_load_pd(e + i), vm), lowest));
    wsum = _mm256_add_pd(wsum, w);
    if (kShift) _mm256_store_pd(e + i, w);
  }
  const double chunk_sum = HorizontalSum(wsum);
  s->sum += chunk_sum;
  if (kShift) {
    __m256d acc[D];
    for (int k = 0; k < D; ++k) acc[k] = _mm256_setzero_pd();
    for (int i = 0; i < n; i += 4) {
      const __m256d w = _mm256_load_pd(e + i);
      for (int k = 0; k < D; ++k) acc[k] = _mm256_fmadd_pd(w, _mm256_load_pd(rows + (k + 1) * stride + i), acc[k]);
    }
    for (int k = 0; k < D; ++k) s->shift[k] += HorizontalSum(acc[k]) - xb[k] * chunk_sum;
  }
}

// z[i] = exp(z[i]) for i < n (z finite, >= -700).
inline void Exp(double* z, int n) {
  int i = 0;
  for (; i + 4 <= n; i += 4) _mm256_storeu_pd(z + i, _ZGVdN4v_exp(_mm256_loadu_pd(z + i)));
  for (; i < n; ++i) z[i] = __builtin_exp(z[i]);
}

#else  // portable

template <int D, bool kShift>
inline void AddChunk(const double* rows, int stride, int n, const double* xb, double xx, double inverse_two_sigma2,
                     State* s) {
  alignas(64) double e[kKernelChunk];
  for (int i = 0; i < n; ++i) e[i] = rows[i] + xx;
  for (int k = 0; k < D; ++k) {
    const double* row = rows + (k + 1) * stride;
    const double a = -2.0 * xb[k];
    for (int i = 0; i < n; ++i) e[i] += row[i] * a;
  }
  double chunk_max = kNegativeInfinity;
  for (int i = 0; i < n; ++i) {
    e[i] *= -inverse_two_sigma2;
    chunk_max = Max(chunk_max, e[i]);
  }
  if (chunk_max > s->max_exponent) Rescale<D, kShift>(chunk_max, s);
  const double m = s->max_exponent;
  for (int i = 0; i < n; ++i) e[i] = Max(e[i] - m, kMinRelativeExponent);
  ExpInPlace(e, n);
  double chunk_sum = 0.0;
  for (int i = 0; i < n; ++i) chunk_sum += e[i];
  s->sum += chunk_sum;
  if (kShift) {
    for (int k = 0; k < D; ++k) {
      const double* row = rows + (k + 1) * stride;
      double acc = 0.0;
      for (int i = 0; i < n; ++i) acc += e[i] * row[i];
      s->shift[k] += acc - xb[k] * chunk_sum;
    }
  }
}

inline void Exp(double* z, int n) { ExpInPlace(z, n); }

#endif

template <int D, bool kShift>
inline void AddBlock(const KernelBlockLayout& layout, int block, const double* x, State* s) {
  double xb[D];
  double xx = 0.0;
  for (int k = 0; k < D; ++k) {
    xb[k] = x[k] - layout.centre[static_cast<int64_t>(k) * layout.num_blocks + block];
    xx += xb[k] * xb[k];
  }
  const int stride = layout.stride;
  const double* rows = layout.data + static_cast<int64_t>(block) * (D + 1) * stride;
  const int count = layout.count[block];
  for (int offset = 0; offset < count; offset += kKernelChunk) {
    const int left = count - offset < kKernelChunk ? count - offset : kKernelChunk;
    AddChunk<D, kShift>(rows + offset, stride, (left + 7) & ~7, xb, xx, layout.inverse_two_sigma2, s);
  }
}

template <int D, bool kShift>
void Sum(const KernelBlockLayout& layout, const double* x, bool cull, KernelSumResult* result) {
  State s;
  const int num_blocks = layout.num_blocks;
  int summed = 0;
  if (!cull || num_blocks == 1) {
    for (int b = 0; b < num_blocks; ++b) AddBlock<D, kShift>(layout, b, x, &s);
    summed = num_blocks;
  } else {
    // Upper bounds of every block's exponents (ball bound, distances rounded towards the block).
    alignas(64) double bound[kMaxKernelBlocks];
    alignas(64) double mass[kMaxKernelBlocks];
    uint16_t order[kMaxKernelBlocks];
    const double inv = layout.inverse_two_sigma2;
    // Loops written to vectorise over blocks: lower distance bounds first, then the exponents.
    // The block first summed is the one the query is deepest in (or nearest to).
    double best_lower = __builtin_inf();
    for (int b = 0; b < num_blocks; ++b) {
      double d2 = 0.0;
      for (int k = 0; k < D; ++k) {
        const double diff = layout.centre[static_cast<int64_t>(k) * num_blocks + b] - x[k];
        d2 += diff * diff;
      }
      const double lower = __builtin_sqrt(d2) * (1.0 - 1e-13) - layout.radius[b];
      bound[b] = lower;
      best_lower = lower < best_lower ? lower : best_lower;
    }
    int best = 0;
    while (best + 1 < num_blocks && !(bound[best] <= best_lower)) ++best;  // (guarded against NaN)
    for (int b = 0; b < num_blocks; ++b) {
      const double clamped = Max(0.0, bound[b]);
      bound[b] = -clamped * clamped * inv;
    }
    AddBlock<D, kShift>(layout, best, x, &s);
    summed = 1;
    const double reference = s.max_exponent;
    // Counting sort of the other blocks by bin.
    auto bin_of = [&](int b) {
      const double below = reference - bound[b];
      return below < 1.0 ? 0 : (below >= kBins - 1 ? kBins - 1 : static_cast<int>(below));
    };
    int bin_start[kBins + 1] = {};
    for (int b = 0; b < num_blocks; ++b) {
      if (b != best) ++bin_start[bin_of(b) + 1];
    }
    for (int j = 0; j < kBins; ++j) bin_start[j + 1] += bin_start[j];
    int fill[kBins];
    for (int j = 0; j < kBins; ++j) fill[j] = bin_start[j];
    for (int b = 0; b < num_blocks; ++b) {
      if (b != best) order[fill[bin_of(b)]++] = static_cast<uint16_t>(b);
    }
    const int num_pending = num_blocks - 1;
    // mass[p]: count * exp(bound - reference) of the block at position p (bins 0 .. kBins - 2),
    // count * exp(-(kBins - 1)) in the last bin (a bound, as its blocks lie at least that far below).
    const int exact_end = bin_start[kBins - 1];
    for (int p = 0; p < exact_end; ++p) {
      const double z = bound[order[p]] - reference;
      mass[p] = z > 690.0 ? 690.0 : (z < kMinRelativeExponent ? kMinRelativeExponent : z);
    }
    Exp(mass, exact_end);
    for (int p = 0; p < exact_end; ++p) mass[p] *= layout.count[order[p]];
    const double far_weight = __builtin_exp(-(kBins - 1.0));
    for (int p = exact_end; p < num_pending; ++p) mass[p] = layout.count[order[p]] * far_weight;
    // Suffix sums, smallest terms first: mass[p] = the bound of everything from position p on.
    // (Bin 0's masses are capped at exp(690); bin 0 is always summed, so the cap never matters.)
    for (int p = num_pending - 2; p >= 0; --p) mass[p] += mass[p + 1];
    const double tolerance = layout.tolerance;
    const double rounding = 1.0 + 1e-12;  // the sums above round by at most 4096 ulp
    double scale = 1.0;                   // exp(max_exponent - reference) >= 1
    double scaled_max = reference;
    int p = 0;
    for (; p < bin_start[1]; ++p) AddBlock<D, kShift>(layout, order[p], x, &s);
    for (; p < num_pending; ++p) {
      if (s.max_exponent != scaled_max) {
        scaled_max = s.max_exponent;
        scale = __builtin_exp(scaled_max - reference);  // +inf past 709: then nothing left matters
      }
      if (mass[p] * rounding <= tolerance * s.sum * scale) break;
      AddBlock<D, kShift>(layout, order[p], x, &s);
    }
    summed += p;
  }
  result->max_exponent = s.max_exponent;
  result->sum = s.sum;
  for (int k = 0; k < 12; ++k) result->shift[k] = k < D ? s.shift[k] : 0.0;
  result->blocks_summed = summed;
}

template <int D>
void SumDimension(const KernelBlockLayout& layout, const double* x, bool cull, bool want_shift,
                  KernelSumResult* result) {
  if (want_shift) {
    Sum<D, true>(layout, x, cull, result);
  } else {
    Sum<D, false>(layout, x, cull, result);
  }
}

}  // namespace

void SumKernels(const KernelBlockLayout& layout, const double* x, bool cull, bool want_shift,
                KernelSumResult* result) {
  switch (layout.d) {
    case 1: return SumDimension<1>(layout, x, cull, want_shift, result);
    case 2: return SumDimension<2>(layout, x, cull, want_shift, result);
    case 3: return SumDimension<3>(layout, x, cull, want_shift, result);
    case 4: return SumDimension<4>(layout, x, cull, want_shift, result);
    case 5: return SumDimension<5>(layout, x, cull, want_shift, result);
    case 6: return SumDimension<6>(layout, x, cull, want_shift, result);
    case 7: return SumDimension<7>(layout, x, cull, want_shift, result);
    case 8: return SumDimension<8>(layout, x, cull, want_shift, result);
    case 9: return SumDimension<9>(layout, x, cull, want_shift, result);
    case 10: return SumDimension<10>(layout, x, cull, want_shift, result);
    case 11: return SumDimension<11>(layout, x, cull, want_shift, result);
    default: return SumDimension<12>(layout, x, cull, want_shift, result);
  }
}

}  // namespace legtrack::internal::LEGTRACK_KERNEL_NAMESPACE
