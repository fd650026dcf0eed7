// exp over an array, vectorised (glibc's libmvec through -ffast-math in this one translation unit,
// whose inputs are finite by contract). Accuracy: within 4 ulp (libmvec's stated bound).
#pragma once

namespace legtrack::internal {

// values[i] = exp(values[i]) for i < count; every input must be finite and >= -700.
void ExpInPlace(double* values, int count);

}  // namespace legtrack::internal
