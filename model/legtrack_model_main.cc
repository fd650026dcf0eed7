// legtrack-model: write a generic or measured leg model, or pose a model through an angles CSV or a
// generated motion.
//   legtrack-model generic --out model.yaml
//   legtrack-model measured --height 1.72 --mass 65 [--thigh-length 0.42 ...] --out model.yaml
//   legtrack-model pose --model model.yaml --pose-csv angles.csv --out DIR [--every N]
//   legtrack-model pose --model model.yaml --motion walking [--cycles 2] --out DIR
#include <CLI/CLI.hpp>

#include "core/cli.h"
#include "core/error.h"
#include "core/log.h"
#include "core/output_transaction.h"
#include "model/model_io.h"
#include "model/model_tool.h"
#include "model/motion_io.h"

namespace legtrack {
namespace {

int Run(int argc, char** argv) {
  CLI::App app{"legtrack-model: the leg model (generic, measured) and posed meshes"};
  app.require_subcommand(1);
  // The tool's own flags (--quiet ...) also after the subcommand, where a user types them last.
  app.fallthrough();
  app.set_version_flag("--version", VersionString());
  bool quiet = false;
  bool ascii = false;
  app.add_flag("--quiet", quiet, "Only warnings and errors");
  app.add_flag("--ascii", ascii, "Write ASCII PLY instead of binary");

  MeshGeneratorOptions mesh;
  auto add_mesh_options = [&](CLI::App* sub) {
    sub->add_option("--points-around", mesh.points_around, "Vertices per cross-section")->capture_default_str();
    sub->add_option("--pelvis-rings", mesh.pelvis_rings, "Cross-sections of the pelvis")->capture_default_str();
    sub->add_option("--thigh-rings", mesh.thigh_rings, "Cross-sections per thigh")->capture_default_str();
    sub->add_option("--shank-rings", mesh.shank_rings, "Cross-sections per shank")->capture_default_str();
    sub->add_option("--foot-rings", mesh.foot_rings, "Cross-sections per foot")->capture_default_str();
  };

  std::string name;
  std::string generic_out;
  CLI::App* generic = app.add_subcommand("generic", "Write the generic model (1.75 m, 70 kg) and its mesh");
  generic->add_option("--out", generic_out, "Model YAML to write (the PLY mesh goes beside it)")->required();
  generic->add_option("--name", name, "Model name written into the file")->default_val("generic");
  add_mesh_options(generic);

  AnthropometricMeasures measures;
  std::string measured_out;
  CLI::App* measured = app.add_subcommand("measured", "Write a model from anthropometric measures");
  measured->add_option("--height", measures.height, "Standing height, m")->required();
  measured->add_option("--mass", measures.mass, "Body mass, kg")->required();
  measured->add_option("--thigh-length", measures.thigh_length, "Hip to knee joint centre, m (default 0.245 x height)");
  measured->add_option("--shank-length", measures.shank_length, "Knee to ankle joint centre, m (default 0.246 x height)");
  measured->add_option("--ankle-height", measures.ankle_height, "Ankle centre above the sole, m (default 0.039 x height)");
  measured->add_option("--foot-length", measures.foot_length, "Heel to toe tip, m (default 0.152 x height)");
  measured->add_option("--foot-breadth", measures.foot_breadth, "Foot breadth, m (default 0.055 x height)");
  measured->add_option("--hip-width", measures.hip_width, "Distance between hip joint centres, m");
  measured->add_option("--pelvis-girth", measures.pelvis_girth, "Hip circumference, m");
  measured->add_option("--thigh-girth", measures.thigh_girth, "Mid-thigh circumference, m");
  measured->add_option("--shank-girth", measures.shank_girth, "Calf circumference, m");
  measured->add_option("--out", measured_out, "Model YAML to write (the PLY mesh goes beside it)")->required();
  measured->add_option("--name", name, "Model name written into the file")->default_val("measured");
  add_mesh_options(measured);

  std::string model_path, csv_path, motion_kind, pose_out;
  PosedMeshOptions pose_options;
  PosePictureOptions picture_options;
  MotionOptions motion_options;
  bool no_picture = false;
  CLI::App* pose = app.add_subcommand(
      "pose", "Pose a model through an angles CSV or a generated motion; write one PLY per frame and a picture");
  pose->add_option("--model", model_path, "Model YAML")->required()->check(CLI::ExistingFile);
  auto* csv_option = pose->add_option("--pose-csv", csv_path, "Angles CSV (frame, time, pelvis_tx..pelvis_rz, 12 joints)")
                         ->check(CLI::ExistingFile);
  auto* motion_option =
      pose->add_option("--motion", motion_kind, "Generate the motion instead: walking or jumping_jack (also writes "
                                                "angles.csv and angles.mot into --out)");
  csv_option->excludes(motion_option);
  const std::vector<CLI::Option*> generator_options = {
      pose->add_option("--cycles", motion_options.num_cycles, "Generated motion: number of cycles")->capture_default_str(),
      pose->add_option("--rate", motion_options.sample_rate, "Generated motion: frame rate, Hz")->capture_default_str(),
      pose->add_option("--speed", motion_options.walking.speed, "Generated walking: speed, m/s")->capture_default_str(),
      pose->add_option("--seed", motion_options.random_seed, "Generated motion: seed of the cycle-to-cycle variation")
          ->capture_default_str()};
  for (CLI::Option* option : generator_options) option->excludes(csv_option);
  pose->add_option("--out", pose_out, "Output folder")->required();
  pose->add_option("--every", pose_options.every, "Write every N-th frame")->capture_default_str()->check(CLI::Range(1, 1000000));
  pose->add_option("--picture-poses", picture_options.num_poses, "Poses drawn in DIR/poses.png")->capture_default_str();
  pose->add_flag("--no-picture", no_picture, "Do not draw DIR/poses.png");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitInputError;
  }
  SetLogQuiet(quiet);
  const PlyEncoding encoding = ascii ? PlyEncoding::kAscii : PlyEncoding::kBinary;

  if (generic->parsed()) {
    const auto mesh_path = WriteGeneratedModel(generic_out, name, AnthropometricMeasures{}, mesh, encoding);
    LogInfo("wrote " + generic_out + " and " + mesh_path.string());
  } else if (measured->parsed()) {
    const auto mesh_path = WriteGeneratedModel(measured_out, name, measures, mesh, encoding);
    LogInfo("wrote " + measured_out + " and " + mesh_path.string());
  } else if (pose->parsed()) {
    // Every option validated before anything is read or written.
    PoseFolderOptions folder;
    folder.meshes = pose_options;
    folder.meshes.encoding = encoding;
    folder.picture = !no_picture;
    folder.picture_options = picture_options;
    std::string error;
    if (folder.picture && !picture_options.IsValid(&error)) ThrowInputError("--picture-poses", error);
    if (!folder.IsValid(&error)) ThrowInputError("legtrack-model pose", error);
    if (!motion_kind.empty()) {
      motion_options.kind = StringToMotionKind(motion_kind, "--motion");
    } else if (csv_path.empty()) {
      ThrowInputError("legtrack-model pose", "give the motion with --pose-csv FILE or --motion walking|jumping_jack");
    }
    CheckOutputFolder(pose_out, "--out");
    const LegModel model = ReadLegModel(model_path);
    Motion motion;
    if (!motion_kind.empty()) {
      motion = GenerateMotionForModel(model, motion_options);
      folder.write_motion = true;
      folder.motion_name = MotionKindToString(motion_options.kind);
    } else {
      motion = ReadMotionCsv(csv_path);
    }
    const auto written = WritePoseFolder(model, motion, pose_out, folder);
    LogInfo("wrote " + std::to_string(written.size()) + " meshes" + (folder.picture ? " and poses.png" : "") +
            " to " + pose_out);
  }
  return 0;
}

}  // namespace
}  // namespace legtrack

int main(int argc, char** argv) {
  return legtrack::RunMain([&] { return legtrack::Run(argc, argv); });
}
