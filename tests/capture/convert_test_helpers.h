// Helpers shared by the convert test files (tests/capture/convert_*_test.cc): printing and bounding
// joint comparisons against a reference, one trial's conversion, AddBiomechanics' subject 4, and the
// tier (a) options and RMSE ranges.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "capture/convert.h"
#include "capture/osim_model.h"
#include "core/opensim_storage.h"
#include "model/leg_model.h"

namespace legtrack::test {

inline constexpr double kDeg = M_PI / 180.0;

inline void PrintComparison(const std::string& title, const std::vector<JointComparison>& rows) {
  std::printf("%s\n  %-34s %6s %9s %9s %9s\n", title.c_str(), "joint", "n", "rmse", "offset", "rmse-off");
  for (const JointComparison& c : rows) {
    std::printf("  %-34s %6d %9.2f %9.2f %9.2f\n", c.joint.c_str(), c.num_samples, c.rmse / kDeg, c.offset / kDeg,
                c.rmse_offset_removed / kDeg);
  }
}

inline const JointComparison* Find(const std::vector<JointComparison>& rows, const std::string& joint) {
  for (const JointComparison& c : rows) {
    if (c.joint.rfind(joint, 0) == 0) return &c;
  }
  return nullptr;
}

// Tier (b) limits: offset-removed RMSE <= 3 deg for hip flexion, knee and ankle, <= 5 deg for hip
// adduction; hip rotation and subtalar reported only.
inline void ExpectTierB(const std::vector<JointComparison>& rows, const std::string& trial, double sagittal_deg = 3.0,
                        double adduction_deg = 5.0) {
  for (const char* side : {"_r", "_l"}) {
    for (const char* joint : {"hip_flexion", "knee_angle", "ankle_angle"}) {
      const JointComparison* c = Find(rows, std::string(joint) + side);
      ASSERT_NE(c, nullptr) << trial << " " << joint << side;
      EXPECT_GT(c->num_samples, 10);
      EXPECT_LE(c->rmse_offset_removed, sagittal_deg * kDeg) << trial << " " << c->joint;
    }
    const JointComparison* c = Find(rows, std::string("hip_adduction") + side);
    ASSERT_NE(c, nullptr);
    EXPECT_LE(c->rmse_offset_removed, adduction_deg * kDeg) << trial << " " << c->joint;
  }
}

inline ConvertedTrial Convert(const std::filesystem::path& trial, const std::filesystem::path& static_trial,
                              const ConvertOptions& options = {}) {
  ConvertOptions o = options;
  o.out_dir = "unused";
  return ConvertOneTrial({trial, static_trial}, o);
}

inline void PrintMarkerFit(const ConvertedTrial& c) {
  if (c.scaling) std::printf("scaling: %s\n", c.scaling->summary.BriefReport().c_str());
  std::printf("ik: %s\n", c.ik.summary.BriefReport().c_str());
}

// AddBiomechanics' scaled model of subject 4 (`dir`: its folder) on Nimble's reading of its functions,
// the reading its poses belong to; `free` adds extra coordinates (e.g. WithFreeLumbar).
inline OsimLegModelAndChain ReadAddBioModel(const std::filesystem::path& dir, OsimReadSummary* summary = nullptr,
                                            OsimReadOptions (*free)(OsimReadOptions) = nullptr) {
  OsimReadOptions read_options;
  read_options.function_reading = OsimFunctionReading::kNimble;
  if (free != nullptr) read_options = free(read_options);
  return ReadOsimLegModelAndChain(dir / "Models/optimized_scale_and_markers.osim", read_options, summary);
}

inline std::vector<std::string> AddBioWalkingTrials() {
  return {"walking1", "walking2", "walking4", "walkingTS1", "walkingTI1", "walkingTO1"};
}

// OpenSim coordinates of a storage row (radians, metres; inDegrees applies to rotations only).
inline std::map<std::string, double> CoordinatesOfRow(const OpenSimStorage& storage, size_t row) {
  std::map<std::string, double> q;
  for (size_t c = 0; c < storage.column_labels.size(); ++c) {
    const std::string& name = storage.column_labels[c];
    if (name == "time") continue;
    const std::string tail = name.size() > 3 ? name.substr(name.size() - 3) : "";
    const bool translation = tail == "_tx" || tail == "_ty" || tail == "_tz";
    q[name] = storage.rows[row][c] * (storage.in_degrees && !translation ? kDeg : 1.0);
  }
  return q;
}

// The reference's poses as ours (on the exact chain of its model).
inline void ReferencePoses(const OsimChainKinematics& chain, const OpenSimStorage& ref, std::vector<double>* times,
                           std::vector<LegPose>* poses) {
  for (size_t row = 0; row < ref.NumRows(); ++row) {
    times->push_back(ref.rows[row][0]);
    poses->push_back(chain.PoseFromOpenSimCoordinates(CoordinatesOfRow(ref, row)));
  }
}

// Tier (a): our IK on the reference's own scaled model, so that the comparison measures the IK and
// not the scaling. Like with like: IK on the exact OpenSim kinematics of the .osim (OsimChainKinematics:
// the walker knee's coupled rotations and translations included), the marker weights of the reference's
// own IK setup (--ik-setup; AddBiomechanics' includes R_HJC / L_HJC), the markers unfiltered (OpenSim
// and AddBiomechanics IK read them raw), the coordinates the setup locks held.
inline ConvertOptions TierAOptions(const std::filesystem::path& ik_setup) {
  ConvertOptions options;
  options.out_dir = "unused";
  options.ik_setup = ik_setup;
  options.ik.filter.cutoff_hz = 0.0;
  for (const OsimIkCoordinateTask& task : ReadOsimIkSetup(ik_setup).coordinate_tasks) {
    if (task.apply && task.value_type == "default_value" && JointIndexFromName(task.name) >= 0) {
      options.ik.locked_joints.push_back(task.name);  // gait2354: subtalar (and mtp, which we weld)
    }
  }
  return options;
}

// Tier (a) RMSE ranges over trials and sides, [configuration][walking, drop jumps][joint group],
// degrees; every row checked against its configuration's limit as it is added.
struct TierARanges {
  static constexpr const char* kGroups[6] = {"hip_flexion", "hip_adduction", "hip_rotation",
                                             "knee_angle",  "ankle_angle",   "subtalar_angle"};
  static constexpr int kMaxConfigurations = 3;
  double lo[kMaxConfigurations][2][6], hi[kMaxConfigurations][2][6];
  TierARanges() {
    for (int k = 0; k < kMaxConfigurations; ++k) {
      for (int dj = 0; dj < 2; ++dj) {
        for (int g = 0; g < 6; ++g) lo[k][dj][g] = 1e9, hi[k][dj][g] = 0.0;
      }
    }
  }
  template <int K>
  void Add(const std::vector<JointComparison>& rows, int k, int dj, const double (&limit)[K][2][6],
           const std::string& what) {
    static_assert(K <= kMaxConfigurations);
    if (k < 0 || k >= K) {
      ADD_FAILURE() << what << ": configuration " << k << " has no limits (" << K << " given)";
      return;
    }
    for (const JointComparison& row : rows) {
      for (int g = 0; g < 6; ++g) {
        if (row.joint.rfind(kGroups[g], 0) != 0) continue;
        lo[k][dj][g] = std::min(lo[k][dj][g], row.rmse / kDeg);
        hi[k][dj][g] = std::max(hi[k][dj][g], row.rmse / kDeg);
        EXPECT_LE(row.rmse, limit[k][dj][g] * kDeg) << what << " " << row.joint << " configuration " << k;
      }
    }
  }
  template <int K>
  void Print(const char* const (&configurations)[K]) const {
    static_assert(K <= kMaxConfigurations);
    for (int k = 0; k < K; ++k) {
      for (int dj = 0; dj < 2; ++dj) {
        std::printf("tier (a) AddBiomechanics %s, %s, RMSE deg:", dj ? "drop jumps" : "walking", configurations[k]);
        for (int g = 0; g < 6; ++g) std::printf(" %s %.1f-%.1f", kGroups[g], lo[k][dj][g], hi[k][dj][g]);
        std::printf("\n");
      }
    }
  }
};

}  // namespace legtrack::test
