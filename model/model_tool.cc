#include "model/model_tool.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/image_file.h"
#include "core/log.h"
#include "core/option_fields.h"
#include "core/output_transaction.h"
#include "core/progress.h"
#include "core/text.h"
#include "core/yaml_io.h"
#include "model/kinematics.h"
#include "model/model_io.h"
#include "model/motion_io.h"
#include "render/legend_strip.h"
#include "render/picture.h"

namespace legtrack {

void PosedMeshOptions::Validate() const {
  if (every < 1) ThrowInputError("PosedMeshOptions.every = " + std::to_string(every), "must be at least 1");
}

namespace {

// The meshes and pose_meshes.yaml into `dir` (the staging folder); the paths they will have in `out_dir`.
std::vector<std::filesystem::path> WriteMeshesInto(const LegModel& model, const Motion& motion,
                                                   const std::filesystem::path& dir,
                                                   const std::filesystem::path& out_dir,
                                                   const PosedMeshOptions& options) {
  LegState state(model);
  std::vector<std::filesystem::path> written;
  const size_t num_frames = motion.NumFrames();
  Progress progress("posing", static_cast<int64_t>((num_frames + options.every - 1) / options.every));
  for (size_t i = 0; i < num_frames; i += options.every) {
    UpdateKinematics(model, motion.poses[i], &state);
    PoseVertices(model, &state);
    char name[32];
    std::snprintf(name, sizeof name, "frame_%06d.ply", motion.first_frame + static_cast<int>(i));
    WritePlyMesh(dir / name, state.vertices_in_world(), model.triangles(), model.vertex_segment(), options.encoding);
    written.push_back(out_dir / name);
    progress.Advance();
  }
  progress.Finish();
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "program" << YAML::Value << VersionString();
  out << YAML::Key << "model" << YAML::Value << model.name();
  out << YAML::Key << "every" << YAML::Value << options.every;
  out << YAML::Key << "encoding" << YAML::Value << PlyEncodingToString(options.encoding);
  out << YAML::Key << "frames_in" << YAML::Value << num_frames;
  out << YAML::Key << "meshes_written" << YAML::Value << written.size();
  out << YAML::Key << "frame" << YAML::Value << "world (z up, floor z = 0), metres";
  out << YAML::EndMap;
  WriteYamlAtomically(dir / "pose_meshes.yaml", out);
  return written;
}

// The nearest existing folder at or above `path`.
std::filesystem::path NearestExistingFolder(std::filesystem::path path) {
  path = std::filesystem::absolute(path);
  std::error_code ec;
  while (!std::filesystem::is_directory(path, ec) && path.has_parent_path() && path != path.parent_path()) {
    path = path.parent_path();
  }
  return path;
}

// Refuses, before writing, a folder of meshes larger than the free space where it goes.
void CheckPoseFolderFits(const LegModel& model, const Motion& motion, const std::filesystem::path& out_dir,
                         const PosedMeshOptions& options) {
  const size_t meshes = (motion.NumFrames() + options.every - 1) / options.every;
  const double mesh_bytes = static_cast<double>(PlyMeshBinaryBytes(model.num_vertices(), model.triangles().size(),
                                                                    !model.vertex_segment().empty())) *
                            (options.encoding == PlyEncoding::kAscii ? 2.5 : 1.0);
  const double needed = meshes * mesh_bytes;
  std::error_code ec;
  const std::filesystem::path folder = NearestExistingFolder(out_dir);
  const std::filesystem::space_info space = std::filesystem::space(folder, ec);
  if (ec || static_cast<double>(space.available) >= needed) return;
  ThrowInputError(out_dir.string(),
                  CountOf(meshes, "mesh", "meshes") + " of " + std::to_string(std::llround(mesh_bytes / 1e3)) +
                      " kB need about " + FormatDouble(std::round(needed / 1e5) / 10) + " MB, but " + folder.string() +
                      " has " + FormatDouble(std::round(space.available / 1e5) / 10) + " MB free",
                  "Free space, choose another folder, or write fewer meshes (--every N)");
}

// Pose folders written before StagedOutputFolder marked its folders hold no marker file. Such a folder
// is taken for ours (and replaced) only when it is unmistakably one and nothing else: its
// pose_meshes.yaml says legtrack wrote it, and every entry is a file `pose` writes (frame_<6 digits>.ply,
// pose_meshes.yaml, angles.csv, angles.mot, poses.png). A user's file beside them makes it the user's
// folder, refused as any other. Without this, every earlier pose folder would have to be deleted by
// hand before a rerun into it.
bool IsPoseFolderOfAnEarlierVersion(const std::filesystem::path& dir) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(dir / "pose_meshes.yaml", ec)) return false;
  try {
    const YAML::Node summary = YAML::LoadFile((dir / "pose_meshes.yaml").string());
    if (!summary.IsMap() || !summary["program"] || !summary["meshes_written"] ||
        summary["program"].as<std::string>().rfind("legtrack ", 0) != 0) {
      return false;
    }
  } catch (const YAML::Exception&) {
    return false;
  }
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    const bool frame = name.size() == 16 && name.starts_with("frame_") && name.ends_with(".ply") &&
                       std::all_of(name.begin() + 6, name.begin() + 12, [](char c) { return c >= '0' && c <= '9'; });
    if (!frame && name != "pose_meshes.yaml" && name != "angles.csv" && name != "angles.mot" && name != "poses.png") {
      return false;
    }
  }
  return !ec;
}

}  // namespace

void PoseFolderOptions::Validate() const {
  meshes.Validate();
  if (picture) picture_options.Validate();
}

std::vector<std::filesystem::path> WritePoseFolder(const LegModel& model, const Motion& motion,
                                                   const std::filesystem::path& out_dir,
                                                   const PoseFolderOptions& options) {
  options.Validate();
  if (motion.NumFrames() == 0) ThrowInputError(out_dir.string(), "the motion has no frames to pose");
  CheckPoseFolderFits(model, motion, out_dir, options.meshes);
  // Staged as a whole: a failed or killed run leaves no frames under out_dir, and a rerun replaces an
  // earlier run's folder instead of leaving its stale frames beside the new ones.
  StagedOutputFolder staged(out_dir, /*replace=*/true, "legtrack-model", IsPoseFolderOfAnEarlierVersion);
  const std::filesystem::path& dir = staged.staging();
  if (options.write_motion) {
    WriteMotionCsv(dir / "angles.csv", motion);
    WriteMotionMot(dir / "angles.mot", motion, options.motion_name);
  }
  std::vector<std::filesystem::path> written = WriteMeshesInto(model, motion, dir, out_dir, options.meshes);
  if (options.picture) WritePosePicture(model, motion, dir / "poses.png", options.picture_options);
  staged.Commit();
  return written;
}

std::vector<std::filesystem::path> WritePosedMeshes(const LegModel& model, const Motion& motion,
                                                    const std::filesystem::path& out_dir,
                                                    const PosedMeshOptions& options) {
  PoseFolderOptions folder;
  folder.meshes = options;
  folder.picture = false;
  return WritePoseFolder(model, motion, out_dir, folder);
}

std::filesystem::path WriteGeneratedModel(const std::filesystem::path& yaml_path, const std::string& name,
                                          const AnthropometricMeasures& measures,
                                          const MeshGeneratorOptions& mesh_options, PlyEncoding encoding) {
  LegModelDefinition definition = GenerateLegModelDefinition(measures, mesh_options);
  definition.name = name;
  const LegModel model = LegModel::FromDefinition(std::move(definition), "generated model");
  return WriteLegModel(yaml_path, model, encoding);
}

Motion GenerateMotionForModel(const LegModel& model, MotionOptions options) {
  options.pelvis_height = model.StandingPose().world_from_pelvis.translation.z();
  options.joint_limits = model.joint_limits();
  return GenerateMotion(options);
}

// ---- Declared fields ------------------------------------------------------------------------------

namespace {

void VisitEncoding(OptionVisitor& v, PlyEncoding* encoding) {
  VisitChoice(v, {"encoding", "PLY encoding: binary or ascii", kNoFlag}, encoding, PlyEncodingToString,
              StringToPlyEncoding, {"binary", "ascii"});
}

}  // namespace

void VisitFields(PosedMeshOptions& o, OptionVisitor& v) {
  v.Field({"every", "Write every N-th frame"}, &o.every);
  VisitEncoding(v, &o.encoding);
}

void VisitFields(PosePictureOptions& o, OptionVisitor& v) {
  v.Field({"num_poses", "Poses drawn in DIR/poses.png", "--picture-poses"}, &o.num_poses);
  v.Field({"panel_width", "Width of one panel, px", kNoFlag}, &o.panel_width);
  v.Field({"panel_height", "Height of one panel, px", kNoFlag}, &o.panel_height);
  v.Field({"supersample", "Supersampling of the renderer", kNoFlag}, &o.supersample);
  v.Field({"legend", "A legend strip under the panels", kNoFlag}, &o.legend);
}

void VisitFields(PoseFolderOptions& o, OptionVisitor& v) {
  v.Section({"meshes", "The posed meshes", "--"}, [&] { VisitFields(o.meshes, v); });
  v.Field({"write_motion", "Also write the motion as angles.csv and angles.mot", kNoFlag}, &o.write_motion);
  v.Field({"motion_name", "Name of the motion in angles.mot", kNoFlag}, &o.motion_name);
  v.Field({"picture", "Do not draw DIR/poses.png", "!--no-picture"}, &o.picture);
  v.Section({"picture_options", "The picture poses.png", "--"}, [&] { VisitFields(o.picture_options, v); });
}

void VisitFields(ModelFileOptions& o, OptionVisitor& v) {
  v.Field({"name", "Model name written into the file"}, &o.name);
  v.Section({"mesh", "The generated mesh", "--"}, [&] { VisitFields(o.mesh, v); });
  VisitEncoding(v, &o.encoding);
}

void VisitFields(MeasuredModelOptions& o, OptionVisitor& v) {
  v.Section({"measures", "The subject's measures", "--"}, [&] { VisitFields(o.measures, v); });
  VisitFields(o.file, v);
}

void VisitFields(PoseCommandOptions& o, OptionVisitor& v) {
  v.Field({"motion",
           "Generate the motion instead: walking or jumping_jack (also writes angles.csv and angles.mot into the "
           "output folder)"},
          &o.motion);
  v.Section({"generator", "The generated motion", "--"}, [&] { VisitFields(o.generator, v); });
  v.Section({"folder", "The folder written", "--"}, [&] { VisitFields(o.folder, v); });
}

std::vector<std::filesystem::path> PoseModel(const std::filesystem::path& model_path,
                                             const std::filesystem::path& pose_csv,
                                             const std::filesystem::path& out_dir,
                                             const PoseCommandOptions& options) {
  // Every option validated before anything is read or written.
  PoseFolderOptions folder = options.folder;
  folder.Validate();
  MotionOptions generator = options.generator;
  if (!options.motion.empty()) {
    if (!pose_csv.empty()) ThrowInputError("legtrack-model pose", "give the motion with --pose-csv FILE or --motion, not both");
    generator.kind = StringToMotionKind(options.motion, "--motion");
  } else if (pose_csv.empty()) {
    ThrowInputError("legtrack-model pose", "give the motion with --pose-csv FILE or --motion walking|jumping_jack");
  }
  CheckOutputFolder(out_dir, "--out");
  const LegModel model = ReadLegModel(model_path);
  Motion motion;
  if (!options.motion.empty()) {
    motion = GenerateMotionForModel(model, generator);
    folder.write_motion = true;
    folder.motion_name = MotionKindToString(generator.kind);
  } else {
    motion = ReadMotionCsv(pose_csv);
  }
  return WritePoseFolder(model, motion, out_dir, folder);
}

void PosePictureOptions::Validate() const {
  auto fail = [](const std::string& field, int value, const std::string& rule) {
    ThrowInputError("PosePictureOptions." + field + " = " + std::to_string(value), rule);
  };
  if (num_poses < 1 || num_poses > 64) fail("num_poses", num_poses, "must be in [1, 64] (the poses drawn in poses.png, --picture-poses)");
  if (panel_width < 16 || panel_width > 4096) fail("panel_width", panel_width, "must be in [16, 4096] px");
  if (panel_height < 16 || panel_height > 4096) fail("panel_height", panel_height, "must be in [16, 4096] px");
  if (supersample < 1 || supersample > 8) fail("supersample", supersample, "must be in [1, 8]");
}

namespace {

// Per segment: +1 on the right leg (the right hip's segment and its descendants), -1 on the left, 0 else.
std::vector<int> SegmentSides(const LegModel& model) {
  const int right_hip = model.joint_segment(kHipFlexionR), left_hip = model.joint_segment(kHipFlexionL);
  std::vector<int> side(model.num_segments(), 0);
  for (int s = 0; s < model.num_segments(); ++s) {
    for (int k = s; k >= 0; k = model.segment_parent(k)) {
      if (k == right_hip || k == left_hip) {
        side[s] = k == right_hip ? 1 : -1;
        break;
      }
    }
  }
  return side;
}

// The panels and the legend strip under them, on the gap colour, as wide as the wider.
ImageU8 StackUnder(const ImageU8& top, const ImageU8& bottom, Bgr8 background) {
  ImageU8 out = MakeBgrImage(std::max(top.width, bottom.width), top.height + bottom.height, background);
  for (int y = 0; y < top.height; ++y) {
    for (int x = 0; x < top.width; ++x) out.SetBgr(x, y, top.Bgr(x, y));
  }
  for (int y = 0; y < bottom.height; ++y) {
    for (int x = 0; x < bottom.width; ++x) out.SetBgr(x, top.height + y, bottom.Bgr(x, y));
  }
  return out;
}

}  // namespace

void WritePosePicture(const LegModel& model, const Motion& motion, const std::filesystem::path& png_path,
                      const PosePictureOptions& options) {
  options.Validate();
  if (motion.NumFrames() == 0) ThrowInputError(png_path.string(), "no frames to draw");
  const int n = std::min<int>(options.num_poses, static_cast<int>(motion.NumFrames()));
  LegState state(model);
  std::vector<TriMesh> posed;            // world frame
  std::vector<Eigen::Vector3d> floor_offsets;     // pelvis position on the floor plane
  TriMesh all_centred;                    // every pose moved to the same floor position
  for (int k = 0; k < n; ++k) {
    const size_t frame = n == 1 ? 0 : (motion.NumFrames() - 1) * k / (n - 1);
    UpdateKinematics(model, motion.poses[frame], &state);
    PoseMeshInto(model, state, &posed.emplace_back());
    Eigen::Vector3d offset = motion.poses[frame].world_from_pelvis.translation;
    offset.z() = 0.0;
    floor_offsets.push_back(offset);
    TriMesh centred = posed.back();
    for (auto& v : centred.vertices) v -= offset;
    all_centred.Append(centred);
  }
  PictureOptions picture;
  picture.supersample = options.supersample;
  const std::vector<int> side = SegmentSides(model);
  bool drawn[3] = {false, false, false};  // left, body, right: whether the mesh has triangles there
  for (int s = 0; s < model.num_segments(); ++s) {
    picture.shading.segment_colours.push_back(side[s] > 0 ? kPoseRightLegColour
                                              : side[s] < 0 ? kPoseLeftLegColour
                                                            : kPoseBodyColour);
  }
  for (const MeshTriangle& t : model.triangles()) drawn[side[t.segment] + 1] = true;
  std::vector<ImageU8> panels;
  // Side view from the subject's right (looking along +y), then the front view (looking along -x).
  for (const Eigen::Vector3d& direction : {Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(-1, 0, 0)}) {
    const LookAtView base =
        FramingView({all_centred}, direction, options.panel_width, options.panel_height, 0.95);
    for (int k = 0; k < n; ++k) {
      LookAtView view = base;
      view.eye += floor_offsets[k];
      view.target += floor_offsets[k];
      panels.push_back(RenderPicture({posed[k]}, view, picture));
    }
  }
  const Bgr8 gap_colour = Bgr8::FromRgb(255, 255, 255);
  ImageU8 image = TileImages(panels, n, 4, gap_colour);
  if (options.legend) {
    std::vector<LegendItem> items;
    if (drawn[2]) items.push_back({"right leg", kPoseRightLegColour});
    if (drawn[0]) items.push_back({"left leg", kPoseLeftLegColour});
    if (drawn[1]) items.push_back({"pelvis", kPoseBodyColour});
    for (const char* note : {"top row: from the right", "bottom row: from the front"}) {
      LegendItem item;
      item.label = note;
      item.swatch = false;
      items.push_back(item);
    }
    LegendStripOptions legend;
    // Labels in proportion to the panels (0.5 at the default 240 x 360 px), readable at the smallest.
    legend.font_scale =
        std::clamp(0.5 * std::min(options.panel_height / 360.0, options.panel_width / 240.0), 0.35, 2.0);
    legend.background = gap_colour;
    image = StackUnder(image, DrawLegendStrip(items, image.width, legend), gap_colour);
  }
  WritePng(png_path, image);
}

}  // namespace legtrack
