// legtrack-calibrate: multi-camera calibration (the default command), targets and tag detection.
//
//   legtrack-calibrate --target TARGET.yaml (--images DIR | --detections DIR) --out RIG.yaml
//       [--fixed-intrinsics RIG_IN.yaml] [--floor-frame NAME] [--frame-rate FPS] [--estimate-k3] ...
//       [the detector options of detect, for --images: --chessboard-method, --decimation, ...]
//   legtrack-calibrate make-target cube|board|aprilgrid|chessboard|charuco [options] --out TARGET.yaml
//   legtrack-calibrate detect --target TARGET.yaml --images DIR --out DETECTIONS_DIR
//   legtrack-calibrate compare REFERENCE_RIG.yaml RIG.yaml [--out REPORT.yaml] [--no-align]
//                              [--detections DIR]
//   legtrack-calibrate import --from FILE [--format auto|pose2sim_toml|qualisys_qca] --out RIG.yaml
#include <CLI/CLI.hpp>

#include <iostream>

#include "calib/calibrate_tool.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/log.h"
#include "core/option_cli.h"

namespace {

using namespace legtrack;  // NOLINT: a main file

int Run(int argc, char** argv) {
  CLI::App app{"legtrack-calibrate: multi-camera calibration from views of a target (AprilTag cube, board or grid, "
               "chessboard, ChArUco). Default command: --target TARGET.yaml --images DIR --out rig.yaml; "
               "subcommands: make-target (describe and print a target), detect (detections only), compare (a rig "
               "against a reference), import (another tool's rig file as rig.yaml)"};
  app.require_subcommand(0, 1);
  // The calibration (no subcommand).
  std::string calib_target, calib_images, calib_detections, calib_fixed, calib_out;
  app.add_option("--target", calib_target, "Target YAML, as make-target writes it (required)");
  app.add_option("--images", calib_images, "Images: one sub-folder per camera, <images>/<camera>/*.png|jpg; images of one instant share a "
                 "file name across the cameras (detected, then calibrated)");
  app.add_option("--detections", calib_detections,
                 "Detections folder: read when no --images, else where detections are written "
                 "(default: <rig>_detections beside --out)");
  app.add_option("--fixed-intrinsics", calib_fixed, "rig.yaml whose cameras keep their intrinsics");
  app.add_option("--out", calib_out, "rig.yaml to write (required): the cameras' intrinsics and poses; beside it <rig>_report.yaml, "
                 "<rig>_options.yaml and per camera <rig>_coverage_<camera>.png and <rig>_uncertainty_<camera>.png");
  CalibrateCommandOptions calib;
  const OptionFlags calib_flags(&app, calib);  // the calibration's and, for --images, the detector's
  bool quiet = false;
  app.add_flag("--quiet", quiet, "Only warnings and errors");
  app.set_version_flag("--version", VersionString());

  // make-target
  CLI::App* make = app.add_subcommand("make-target", "Write a target YAML and its printable face images");
  make->require_subcommand(1);
  std::string out_yaml;
  double dpi = 300;
  auto outputs = [&](CLI::App* sub, const char* what) {
    sub->add_option("--out", out_yaml, std::string("Target YAML to write (") + what + " beside it)")->required();
    sub->add_option("--dpi", dpi, "Print resolution of the printable images, dots per inch")->capture_default_str();
  };
  CubeTargetOptions cube;
  CLI::App* cube_cmd = make->add_subcommand("cube", "A cube with n x n tags on each of its six faces");
  const OptionFlags cube_flags(cube_cmd, cube);
  BoardTargetOptions board;
  CLI::App* board_cmd = make->add_subcommand("board", "A flat board of rows x cols tags");
  const OptionFlags board_flags(board_cmd, board);
  AprilGridTargetOptions grid;
  CLI::App* grid_cmd = make->add_subcommand("aprilgrid", "A Kalibr-style AprilGrid (2-bit border, corner squares)");
  const OptionFlags grid_flags(grid_cmd, grid);
  ChessboardTargetOptions chess;
  CLI::App* chess_cmd = make->add_subcommand("chessboard", "A chessboard (corners identified by position)");
  const OptionFlags chess_flags(chess_cmd, chess);
  CharucoTargetOptions charuco;
  CLI::App* charuco_cmd = make->add_subcommand("charuco", "A ChArUco board (OpenCV aruco; corners with ids)");
  const OptionFlags charuco_flags(charuco_cmd, charuco);
  for (CLI::App* sub : {cube_cmd, board_cmd, grid_cmd}) outputs(sub, "face PNGs go");
  for (CLI::App* sub : {chess_cmd, charuco_cmd}) outputs(sub, "the board PNG goes");

  // detect
  CLI::App* detect = app.add_subcommand("detect", "Detect the target (tags, chessboard or ChArUco corners) in <images>/<camera>/*.png|jpg");
  std::string target_path, images_dir, out_dir;
  detect->add_option("--target", target_path, "Target YAML, as make-target writes it")->required();
  detect->add_option("--images", images_dir, "Folder with one sub-folder per camera")->required();
  detect->add_option("--out", out_dir, "Detections folder (detections.yaml/.csv, cache/)")->required();
  DetectionRunOptions detect_options;
  const OptionFlags detect_flags(detect, detect_options);

  // compare
  CLI::App* compare = app.add_subcommand(
      "compare", "Compare a calibrated rig with a reference (truth) rig after a rigid alignment (calib/rig_compare.h)");
  CompareCommandInputs compared;
  bool no_align = false;
  compare->add_option("reference", compared.reference, "Reference rig.yaml (e.g. a synthetic session's truth)")->required();
  compare->add_option("rig", compared.rig, "Calibrated rig.yaml")->required();
  compare->add_option("--out", compared.out, "Report YAML to write (default: the terminal only)");
  compare->add_flag("--no-align", no_align, "Compare in the rigs' own world frames");
  compare->add_option("--detections", compared.detections,
                      "The calibration's detection folder (or its detections.yaml; a calibration writes it "
                      "next to rig.yaml as rig_detections): also compare the distortion over the region the "
                      "cameras saw the target in");
  AddOptionSchemaFlag(compare);

  // import
  CLI::App* import = app.add_subcommand(
      "import", "Another tool's calibration (Anipose / Pose2Sim TOML, Qualisys .qca.txt) as rig.yaml (calib/rig_import.h)");
  std::string import_from, import_out;
  import->add_option("--from", import_from, "The rig file to import")->required();
  import->add_option("--out", import_out, "rig.yaml to write")->required();
  RigImportOptions import_options;
  const OptionFlags import_flags(import, import_options);

  // --quiet also after a subcommand, where a user types it last (the calibration's other options stay
  // the default command's: a subcommand given one of them says so).
  for (CLI::App* sub : {cube_cmd, board_cmd, grid_cmd, chess_cmd, charuco_cmd, detect, compare, import}) {
    sub->add_flag("--quiet", quiet, "Only warnings and errors");
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (make->parsed() && make->get_subcommands().empty() && dynamic_cast<const CLI::RequiredError*>(&e) != nullptr) {
      // CLI11 says only "A subcommand is required": name the kinds.
      std::cerr << "error: make-target needs the kind of target: cube, board, aprilgrid, chessboard or charuco (e.g. "
                   "legtrack-calibrate make-target cube --out target/cube.yaml; a kind's options: make-target KIND "
                   "--help)\n";
      return kExitInputError;
    }
    return app.exit(e) == 0 ? 0 : kExitInputError;  // --help and --version exit 0, mistakes as bad input
  }
  SetLogQuiet(quiet);

  if (make->parsed()) {
    Target target;
    if (cube_cmd->parsed()) {
      cube_flags.ApplyTo(&cube);
      target = MakeCubeTarget(cube, dpi);
    } else if (board_cmd->parsed()) {
      board_flags.ApplyTo(&board);
      target = MakeBoardTarget(board, dpi);
    } else if (chess_cmd->parsed()) {
      chess_flags.ApplyTo(&chess);
      target = MakeChessboardTarget(chess, dpi);
    } else if (charuco_cmd->parsed()) {
      charuco_flags.ApplyTo(&charuco);
      target = MakeCharucoTarget(charuco, dpi);
    } else {
      grid_flags.ApplyTo(&grid);
      target = MakeAprilGridTarget(grid, dpi);
    }
    MakeTargetCommand(target, out_yaml);
    return 0;
  }
  if (compare->parsed()) {
    compared.align = !no_align;
    CompareCommand(compared);
    return 0;
  }
  if (import->parsed()) {
    import_flags.ApplyTo(&import_options);
    ImportCommand(import_from, import_out, import_options);
    return 0;
  }
  if (detect->parsed()) {
    detect_flags.ApplyTo(&detect_options);
    DetectCommand(target_path, images_dir, out_dir, detect_options);
    return 0;
  }
  if (calib_target.empty() || calib_out.empty() || (calib_images.empty() && calib_detections.empty())) {
    ThrowInputError("command line", "the calibration needs --target, --out and --images or --detections",
                    "legtrack-calibrate --target T.yaml --images DIR --out rig.yaml (or a subcommand: "
                    "make-target, detect, compare, import; see --help)");
  }
  calib_flags.ApplyTo(&calib);
  return CalibrateCommand({calib_target, calib_images, calib_detections, calib_fixed, calib_out}, calib);
}

}  // namespace

int main(int argc, char** argv) {
  return legtrack::RunMain([&] { return Run(argc, argv); });
}
