#include "prior/vector_exp.h"

#include <cmath>

namespace legtrack::internal {

void ExpInPlace(double* values, int count) {
#pragma omp simd
  for (int i = 0; i < count; ++i) values[i] = std::exp(values[i]);
}

}  // namespace legtrack::internal
