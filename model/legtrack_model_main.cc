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
#include "core/option_cli.h"
#include "model/model_tool.h"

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

  std::string generic_out;
  ModelFileOptions generic_options;
  CLI::App* generic = app.add_subcommand("generic", "Write the generic model (1.75 m, 70 kg) and its mesh");
  generic->add_option("--out", generic_out, "Model YAML to write (the PLY mesh goes beside it)")->required();
  OptionFlags generic_flags(generic, generic_options);

  std::string measured_out;
  MeasuredModelOptions measured_options;
  CLI::App* measured = app.add_subcommand("measured", "Write a model from anthropometric measures");
  measured->add_option("--out", measured_out, "Model YAML to write (the PLY mesh goes beside it)")->required();
  OptionFlags measured_flags(measured, measured_options);
  for (const char* name : {"--height", "--mass"}) measured->get_option(name)->required()->default_str("");

  std::string model_path, csv_path, pose_out;
  PoseCommandOptions pose_options;
  CLI::App* pose = app.add_subcommand(
      "pose", "Pose a model through an angles CSV or a generated motion; write one PLY per frame and a picture");
  pose->add_option("--model", model_path, "Model YAML")->required()->check(CLI::ExistingFile);
  auto* csv_option = pose->add_option("--pose-csv", csv_path, "Angles CSV (frame, time, pelvis_tx..pelvis_rz, 12 joints)")
                         ->check(CLI::ExistingFile);
  pose->add_option("--out", pose_out, "Output folder")->required();
  OptionFlags pose_flags(pose, pose_options);
  csv_option->excludes(pose->get_option("--motion"));
  for (const char* name : {"--cycles", "--rate", "--speed", "--seed"}) pose->get_option(name)->excludes(csv_option);
  pose->get_option("--every")->check(CLI::Range(1, 1000000));

  if (const auto code = ParseCommandLine(app, argc, argv)) return *code;
  SetLogQuiet(quiet);

  if (generic->parsed()) {
    generic_flags.ApplyTo(&generic_options);
    if (ascii) generic_options.encoding = PlyEncoding::kAscii;
    const auto mesh_path = WriteGeneratedModel(generic_out, generic_options.name, AnthropometricMeasures{},
                                               generic_options.mesh, generic_options.encoding);
    LogInfo("wrote " + generic_out + " and " + mesh_path.string());
  } else if (measured->parsed()) {
    measured_flags.ApplyTo(&measured_options);
    ModelFileOptions& file = measured_options.file;
    if (ascii) file.encoding = PlyEncoding::kAscii;
    const auto mesh_path = WriteGeneratedModel(measured_out, file.name, measured_options.measures, file.mesh, file.encoding);
    LogInfo("wrote " + measured_out + " and " + mesh_path.string());
  } else if (pose->parsed()) {
    pose_flags.ApplyTo(&pose_options);
    if (ascii) pose_options.folder.meshes.encoding = PlyEncoding::kAscii;
    const auto written = PoseModel(model_path, csv_path, pose_out, pose_options);
    LogInfo("wrote " + std::to_string(written.size()) + " meshes" + (pose_options.folder.picture ? " and poses.png" : "") +
            " to " + pose_out);
  }
  return 0;
}

}  // namespace
}  // namespace legtrack

int main(int argc, char** argv) {
  return legtrack::RunMain([&] { return legtrack::Run(argc, argv); });
}
