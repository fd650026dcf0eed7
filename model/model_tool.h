// The library side of `legtrack-model` (the executable is a thin CLI over these): write a generic
// or measured model, and pose a model through an angles CSV into per-frame PLY meshes.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/joints.h"
#include "model/leg_model.h"
#include "model/mesh_ply.h"
#include "model/model_generator.h"

namespace legtrack {

// One row of an angles CSV (DESIGN.md "Tracking results": frame, time, the 6 root parameters
// pelvis_tx..pelvis_rz, the 12 joints by name; other columns are ignored).
struct PoseFrame {
  int frame = 0;
  double time = 0.0;  // s
  PoseParameters parameters = PoseParameters::Zero();
};

// Reads an angles CSV. InputError naming the file, line and column for a missing column, a
// non-number or a non-integer frame number.
// TODO(merge): replace by the motion library's reader (model/motion.h) when it lands.
std::vector<PoseFrame> ReadAnglesCsv(const std::filesystem::path& path);

struct PosedMeshOptions {
  // Write every N-th row of the CSV (1: all). Range >= 1.
  int every = 1;
  // PLY encoding of the meshes. Binary is ~3x smaller and faster to write.
  PlyEncoding encoding = PlyEncoding::kBinary;

  bool IsValid(std::string* error) const;
};

// Writes <out_dir>/frame_<frame, 6 digits>.ply (world frame, segment colours) for every selected
// frame, and <out_dir>/pose_meshes.yaml with the resolved options and the program version.
// Returns the paths written (meshes only).
std::vector<std::filesystem::path> WritePosedMeshes(const LegModel& model, const std::vector<PoseFrame>& frames,
                                                    const std::filesystem::path& out_dir,
                                                    const PosedMeshOptions& options = {});

// Generates a model named `name` for `measures` and writes it (YAML + PLY beside it). Returns the
// mesh path.
std::filesystem::path WriteGeneratedModel(const std::filesystem::path& yaml_path, const std::string& name,
                                          const AnthropometricMeasures& measures,
                                          const MeshGeneratorOptions& mesh_options = {},
                                          PlyEncoding encoding = PlyEncoding::kBinary);

}  // namespace legtrack
