#include "capture/marker_outliers.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/csv.h"
#include "core/error.h"
#include "core/option_fields.h"

namespace legtrack {

void GapOutlierOptions::Validate() const {
  if (!(threshold > 0.0) || !std::isfinite(threshold)) {
    ThrowInputError("ik.gap_outliers.threshold = " + FormatDouble(threshold), "must be a finite distance > 0 m");
  }
  if (window_frames < 3) {
    ThrowInputError("ik.gap_outliers.window_frames = " + std::to_string(window_frames), "must be >= 3");
  }
}

namespace {

// Lagrange polynomial through (t[k], p[k]), evaluated at `at`.
Eigen::Vector3d Lagrange(const std::vector<double>& t, const std::vector<Eigen::Vector3d>& p, double at) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < t.size(); ++i) {
    double w = 1.0;
    for (size_t j = 0; j < t.size(); ++j) {
      if (j != i) w *= (at - t[j]) / (t[i] - t[j]);
    }
    sum += w * p[i];
  }
  return sum;
}

}  // namespace

GapOutlierResult RejectGapOutliers(const MarkerRecording& recording, const GapOutlierOptions& options,
                                   const std::vector<int>& columns) {
  options.Validate();
  GapOutlierResult result{recording, {}, 0};
  if (!options.enabled) return result;
  MarkerRecording& rec = result.cleaned;
  const int n = rec.NumFrames();
  std::vector<char> valid(n);
  std::vector<int> edges;
  std::vector<RejectedSample> pass_rejected;
  std::vector<char> tested(n);
  std::vector<int> tested_columns = columns;
  if (tested_columns.empty()) {
    for (int m = 0; m < rec.NumMarkers(); ++m) tested_columns.push_back(m);
  }
  std::sort(tested_columns.begin(), tested_columns.end());
  tested_columns.erase(std::unique(tested_columns.begin(), tested_columns.end()), tested_columns.end());
  for (int m : tested_columns) {
    LEGTRACK_CHECK(m >= 0 && m < rec.NumMarkers()) << "marker column " << m;
    std::vector<RejectedSample> rejected_here;
    std::fill(tested.begin(), tested.end(), 0);
    // Passes until nothing more is rejected: a rejected sample turns its neighbour into a gap edge.
    for (int pass = 0; pass < n; ++pass) {
      for (int f = 0; f < n; ++f) valid[f] = rec.IsValid(f, m);
      auto is_edge = [&](int f) { return valid[f] && ((f > 0 && !valid[f - 1]) || (f + 1 < n && !valid[f + 1])); };
      auto is_support = [&](int f) { return f >= 0 && f < n && valid[f] && !is_edge(f); };
      edges.clear();
      for (int f = 0; f < n; ++f) {
        if (is_edge(f)) edges.push_back(f);
      }
      pass_rejected.clear();
      for (int f : edges) {
        if (!tested[f]) {
          tested[f] = 1;
          ++result.num_tested;
        }
        std::vector<int> before, after;
        for (int k = f - 1; k >= std::max(0, f - options.window_frames) && before.size() < 3; --k) {
          if (is_support(k)) before.push_back(k);
        }
        for (int k = f + 1; k <= std::min(n - 1, f + options.window_frames) && after.size() < 3; ++k) {
          if (is_support(k)) after.push_back(k);
        }
        std::vector<int> support;
        if (before.size() >= 2 && after.size() >= 2) {
          support = {before[1], before[0], after[0], after[1]};
        } else if (after.size() >= 3) {
          support = after;
        } else if (before.size() >= 3) {
          support = before;
        }
        double deviation = std::numeric_limits<double>::quiet_NaN();
        if (!support.empty()) {
          std::vector<double> t;
          std::vector<Eigen::Vector3d> p;
          for (int k : support) {
            t.push_back(rec.Time(k));
            p.push_back(rec.Position(k, m));
          }
          deviation = (rec.Position(f, m) - Lagrange(t, p, rec.Time(f))).norm();
          if (deviation <= options.threshold) continue;
        }
        pass_rejected.push_back({f, m, deviation});
      }
      if (pass_rejected.empty()) break;
      for (const RejectedSample& r : pass_rejected) {
        rec.SetMissing(r.frame, m);
        rejected_here.push_back(r);
      }
    }
    std::sort(rejected_here.begin(), rejected_here.end(),
              [](const RejectedSample& a, const RejectedSample& b) { return a.frame < b.frame; });
    result.rejected.insert(result.rejected.end(), rejected_here.begin(), rejected_here.end());
  }
  return result;
}

void VisitFields(GapOutlierOptions& o, OptionVisitor& v) {
  v.Field({"enabled", "Reject gap-edge marker samples that disagree with the marker's trajectory"}, &o.enabled);
  v.Field({"threshold", "Largest distance of a gap-edge sample from its prediction, m"}, &o.threshold);
  v.Field({"window_frames", "How far support samples may lie from the tested sample, frames"}, &o.window_frames);
}

}  // namespace legtrack
