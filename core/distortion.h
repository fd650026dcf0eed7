// OpenCV's distortion formula (the "plumb bob" of core/camera.h's file comment) written once,
// templated on the scalar: the camera model evaluates it in double (core/camera.h Distort), the
// calibration's Ceres cost in ceres::Jet (automatic derivatives). Header-only, no Ceres: any T with
// double's arithmetic works.
#pragma once

namespace legtrack {

// The distorted normalised point (x_d, y_d) of the normalised point (x, y), for the coefficients
// k = (k1, k2, p1, p2, k3) in OpenCV's order (Distortion::ToVector), r^2 = x^2 + y^2:
//   x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
//   y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
template <typename T>
inline void DistortNormalized(const T* k, const T& x, const T& y, T* x_d, T* y_d) {
  const T x2 = x * x, y2 = y * y, xy = x * y;
  const T r2 = x2 + y2;
  const T radial = T(1.0) + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
  *x_d = x * radial + T(2.0) * k[2] * xy + k[3] * (r2 + T(2.0) * x2);
  *y_d = y * radial + k[2] * (r2 + T(2.0) * y2) + T(2.0) * k[3] * xy;
}

}  // namespace legtrack
