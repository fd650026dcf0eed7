#include "capture/marker_filter.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/csv.h"
#include "core/error.h"

namespace legtrack {

void MarkerFilterOptions::Validate() const {
  if (!(cutoff_hz >= 0.0) || !std::isfinite(cutoff_hz)) {
    ThrowInputError("filter.cutoff_hz = " + FormatDouble(cutoff_hz), "must be a finite number >= 0 (0 = off)");
  }
  if (min_run_frames < 4) {
    ThrowInputError("filter.min_run_frames = " + std::to_string(min_run_frames), "must be >= 4");
  }
}

namespace {

struct Biquad {
  double b0, b1, b2, a1, a2;
};

// 2nd-order Butterworth low-pass by the bilinear transform with pre-warping (Winter 2009 eq. 3.9ff).
Biquad ButterworthLowPass(double cutoff_hz, double rate_hz) {
  const double wc = std::tan(M_PI * cutoff_hz / rate_hz);
  const double k1 = std::sqrt(2.0) * wc, k2 = wc * wc;
  const double a0 = 1.0 + k1 + k2;
  Biquad f;
  f.b0 = k2 / a0;
  f.b1 = 2.0 * f.b0;
  f.b2 = f.b0;
  f.a1 = 2.0 * (k2 - 1.0) / a0;
  f.a2 = (1.0 - k1 + k2) / a0;
  return f;
}

// In-place single pass with initial conditions set to the first sample's steady state.
void Pass(const Biquad& f, std::vector<double>* x) {
  if (x->empty()) return;
  const double x0 = (*x)[0];
  double xm1 = x0, xm2 = x0, ym1 = x0, ym2 = x0;
  for (double& v : *x) {
    const double y = f.b0 * v + f.b1 * xm1 + f.b2 * xm2 - f.a1 * ym1 - f.a2 * ym2;
    xm2 = xm1;
    xm1 = v;
    ym2 = ym1;
    ym1 = y;
    v = y;
  }
}

void FiltFilt(const Biquad& f, std::vector<double>* signal, std::vector<double>* work) {
  const int n = static_cast<int>(signal->size());
  const int pad = std::min(n - 1, 6);  // 3 x filter order (2)
  work->clear();
  const double first = signal->front(), last = signal->back();
  for (int i = pad; i >= 1; --i) work->push_back(2.0 * first - (*signal)[i]);
  work->insert(work->end(), signal->begin(), signal->end());
  for (int i = 1; i <= pad; ++i) work->push_back(2.0 * last - (*signal)[n - 1 - i]);
  Pass(f, work);
  std::reverse(work->begin(), work->end());
  Pass(f, work);
  std::reverse(work->begin(), work->end());
  std::copy(work->begin() + pad, work->begin() + pad + n, signal->begin());
}

}  // namespace

MarkerRecording LowPassFilterMarkers(const MarkerRecording& recording, const MarkerFilterOptions& options) {
  options.Validate();
  MarkerRecording out = recording;
  if (options.cutoff_hz == 0.0 || recording.NumFrames() < options.min_run_frames) return out;
  const double rate = recording.frame_rate();
  // Double-pass correction (Winter 2009 sec. 3.4.4.3).
  const double correction = std::pow(std::sqrt(2.0) - 1.0, 0.25);
  const double design_hz = options.cutoff_hz / correction;
  if (!(rate > 0.0) || design_hz >= 0.5 * rate) {
    ThrowInputError(recording.source().string(),
                    "filter cut-off " + FormatDouble(options.cutoff_hz) + " Hz is too high for a frame rate of " +
                        FormatDouble(rate) + " Hz",
                    "Use a cut-off below " + FormatDouble(0.5 * rate * correction) + " Hz or 0 to turn filtering off");
  }
  const Biquad f = ButterworthLowPass(design_hz, rate);
  std::vector<double> signal, work;
  for (int m = 0; m < recording.NumMarkers(); ++m) {
    int frame = 0;
    while (frame < recording.NumFrames()) {
      if (!recording.IsValid(frame, m)) {
        ++frame;
        continue;
      }
      int end = frame;
      while (end < recording.NumFrames() && recording.IsValid(end, m)) ++end;
      if (end - frame >= options.min_run_frames) {
        for (int axis = 0; axis < 3; ++axis) {
          signal.clear();
          for (int k = frame; k < end; ++k) signal.push_back(recording.Position(k, m)[axis]);
          FiltFilt(f, &signal, &work);
          for (int k = frame; k < end; ++k) {
            Eigen::Vector3d p = out.Position(k, m);
            p[axis] = signal[k - frame];
            out.SetPosition(k, m, p);
          }
        }
      }
      frame = end;
    }
  }
  return out;
}

}  // namespace legtrack
