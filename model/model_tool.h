// The library side of `legtrack-model` (the executable is a thin CLI over these): write a generic
// or measured model, generate a motion fitted to a model, pose a model through a motion into
// per-frame PLY meshes, and draw a picture of the posed model.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/image.h"
#include "model/leg_model.h"
#include "model/mesh_ply.h"
#include "model/model_generator.h"
#include "model/motion.h"

namespace legtrack {

class OptionVisitor;

struct PosedMeshOptions {
  // Write every N-th frame of the motion (1: all). Range >= 1.
  int every = 1;
  // PLY encoding of the meshes. Binary is ~3x smaller and faster to write.
  PlyEncoding encoding = PlyEncoding::kBinary;

  // Throws InputError "<Struct>.<field> = <value>: <rule>" for the first value out of range.
  void Validate() const;
};
void VisitFields(PosedMeshOptions& options, OptionVisitor& visit);

// Writes <out_dir>/frame_<frame, 6 digits>.ply (world frame, segment colours) for every selected
// frame, and <out_dir>/pose_meshes.yaml with the resolved options and the program version: a
// WritePoseFolder without picture. Returns the paths written (meshes only).
std::vector<std::filesystem::path> WritePosedMeshes(const LegModel& model, const Motion& motion,
                                                    const std::filesystem::path& out_dir,
                                                    const PosedMeshOptions& options = {});

struct PoseFolderOptions;  // below

// Writes the folder of `legtrack-model pose` whole or not at all: the meshes and pose_meshes.yaml (as
// WritePosedMeshes), angles.csv and angles.mot of the motion when options.write_motion, poses.png
// when options.picture. Every option is validated and the meshes' size checked against the free space
// before anything is written; the folder is staged (core/output_transaction.h StagedOutputFolder:
// "<out_dir>.partial", renamed at the end), so a failed or killed run leaves nothing under out_dir,
// and an earlier run's folder is replaced whole (no stale frames). A folder holding files this
// program did not write is refused (InputError), never changed. Returns the meshes' final paths.
std::vector<std::filesystem::path> WritePoseFolder(const LegModel& model, const Motion& motion,
                                                   const std::filesystem::path& out_dir,
                                                   const PoseFolderOptions& options);

// Generates a model named `name` for `measures` and writes it (YAML + PLY beside it). Returns the
// mesh path.
std::filesystem::path WriteGeneratedModel(const std::filesystem::path& yaml_path, const std::string& name,
                                          const AnthropometricMeasures& measures,
                                          const MeshGeneratorOptions& mesh_options = {},
                                          PlyEncoding encoding = PlyEncoding::kBinary);

// The options of a generated model file (`legtrack-model generic`: the generic measures).
struct ModelFileOptions {
  // Model name written into the file.
  std::string name = "generic";
  MeshGeneratorOptions mesh;
  PlyEncoding encoding = PlyEncoding::kBinary;
};
void VisitFields(ModelFileOptions& options, OptionVisitor& visit);

// The options of a model for a subject's measures (`legtrack-model measured`).
struct MeasuredModelOptions {
  AnthropometricMeasures measures;
  ModelFileOptions file{"measured", {}, PlyEncoding::kBinary};
};
void VisitFields(MeasuredModelOptions& options, OptionVisitor& visit);

// GenerateMotion for this model: the pelvis height comes from the model's standing pose (so the
// feet of the generated motion reach the model's floor), the joint limits from the model file.
// Other fields of `options` are used as given.
Motion GenerateMotionForModel(const LegModel& model, MotionOptions options);

struct PosePictureOptions {
  // Number of poses drawn, evenly spaced over the motion (first and last included). Range [1, 64].
  int num_poses = 8;
  // Size of one panel, pixels. Two rows of panels are drawn: side view (from the subject's right)
  // and front view. Range [16, 4096].
  int panel_width = 240;
  int panel_height = 360;
  // Supersampling of the renderer (anti-aliasing), see render/picture.h PictureOptions. Range [1, 8].
  int supersample = 2;
  // A legend strip under the panels (default on): which colour is the right leg, the left leg and the
  // pelvis, and which row is which view; widened to the legend at sizes narrower than it.
  bool legend = true;

  // Throws InputError "<Struct>.<field> = <value>: <rule>" for the first value out of range.
  void Validate() const;
};
void VisitFields(PosePictureOptions& options, OptionVisitor& visit);

struct PoseFolderOptions {
  PosedMeshOptions meshes;
  // Also write the motion as angles.csv and angles.mot (`motion_name` names the .mot's Storage).
  bool write_motion = false;
  std::string motion_name = "legtrack";
  // Draw poses.png (default on) with these options.
  bool picture = true;
  PosePictureOptions picture_options;

  // meshes.Validate(), and picture_options.Validate() when picture (InputError naming the field).
  void Validate() const;
};
void VisitFields(PoseFolderOptions& options, OptionVisitor& visit);

// The options of `legtrack-model pose`: the motion, read or generated, and the folder written.
struct PoseCommandOptions {
  // The motion generated for the model when no angles file is given: "walking" or "jumping_jack"
  // ("": none).
  std::string motion;
  // Its options (the kind comes from `motion`; the pelvis height and joint limits from the model).
  MotionOptions generator;
  // The folder; a generated motion sets write_motion and motion_name.
  PoseFolderOptions folder;
};
void VisitFields(PoseCommandOptions& options, OptionVisitor& visit);

// Poses the model of `model_path` through the angles CSV `pose_csv` or, with pose_csv empty, through
// options.motion generated for it, into the folder `out_dir` (WritePoseFolder). Every option and the
// output folder are checked before anything is read or written. Returns the meshes' final paths.
std::vector<std::filesystem::path> PoseModel(const std::filesystem::path& model_path,
                                             const std::filesystem::path& pose_csv,
                                             const std::filesystem::path& out_dir,
                                             const PoseCommandOptions& options);

inline constexpr Bgr8 kPoseRightLegColour = Bgr8::FromRgb(214, 39, 40);   // red
inline constexpr Bgr8 kPoseLeftLegColour = Bgr8::FromRgb(31, 119, 180);   // blue
inline constexpr Bgr8 kPoseBodyColour = Bgr8::FromRgb(170, 170, 170);     // grey

// Renders the model in `num_poses` poses of `motion` (side row above front row) and writes a PNG
// atomically. Each panel is framed on the subject at that pose, so progression does not move it
// out of view; the side panels share one scale, as do the front panels. The right leg (the segments
// from the right hip down) is drawn in kPoseRightLegColour, the left leg in kPoseLeftLegColour, the
// rest (the pelvis) in kPoseBodyColour, the colours of legtrack-convert's right and left angle curves;
// with options.legend the legend strip names them (its labels scale with the panels).
void WritePosePicture(const LegModel& model, const Motion& motion, const std::filesystem::path& png_path,
                      const PosePictureOptions& options = {});

}  // namespace legtrack
