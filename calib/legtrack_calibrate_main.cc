// legtrack-calibrate: multi-camera calibration (the default command), targets and tag detection.
//
//   legtrack-calibrate --target TARGET.yaml (--images DIR | --detections DIR) --out RIG.yaml
//       [--fixed-intrinsics RIG_IN.yaml] [--floor-frame NAME] [--frame-rate FPS] [--estimate-k3] ...
//       [the detector options of detect, for --images: --chessboard-method, --decimation, ...]
//   legtrack-calibrate make-target cube|board|aprilgrid|chessboard|charuco [options] --out TARGET.yaml
//   legtrack-calibrate detect --target TARGET.yaml --images DIR --out DETECTIONS_DIR
//   legtrack-calibrate compare REFERENCE_RIG.yaml RIG.yaml [--out REPORT.yaml] [--no-align]
//                              [--detections DIR]
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>

#include "calib/calibration_io.h"
#include "calib/detection_run.h"
#include "calib/point_target.h"
#include "calib/detections.h"
#include "calib/rig_compare.h"
#include "calib/target_generator.h"
#include "core/cli.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/log.h"
#include "core/output_transaction.h"
#include "core/rig_io.h"
#include "core/text.h"

namespace {

using namespace legtrack;  // NOLINT: a main file

// The detector options, defined once for the `detect` subcommand and the one-step calibration from
// images (the default command), which detect the same way.
struct DetectionCli {
  DetectionRunOptions run;
  std::string refinement = "none", jpeg_decoder = "apriltag", chessboard_method = "classic";
  bool fixed_subpix_window = false, no_cache = false;

  // `num_threads`: whether the options get their own --num-threads (the calibration shares its own).
  void AddTo(CLI::App* app, bool num_threads) {
    app->add_option("--decimation", run.detector.decimation,
                    "Tags: quad search decimation (>= 1): 2 is faster, 1 finds smaller tags (on the demo's 640x480 "
                    "cube views 855 tags against 583 at 2)")
        ->capture_default_str();
    app->add_option("--blur", run.detector.blur, "Tags: quad search blur sigma, pixels")->capture_default_str();
    app->add_option("--refine-edges", run.detector.refine_edges, "Tags: snap edges to gradients")->capture_default_str();
    app->add_option("--max-hamming", run.detector.max_hamming, "Tags: corrected bits accepted (0..2; fewer: fewer false tags, more missed)")
        ->capture_default_str();
    app->add_option("--refinement", refinement, "Tags: corner refinement, none (the library's corners) | edgelines (sub-pixel corners "
                    "from each tag's four edge lines: more accurate, slower)")->capture_default_str();
    app->add_option("--jpeg-decoder", jpeg_decoder,
                    "How JPEG images are decoded: apriltag (the tag library's own decoder, as its reference "
                    "detections were made) | opencv")->capture_default_str();
    app->add_option("--chessboard-method", chessboard_method,
                    "Chessboards: classic (findChessboardCorners) | sb (findChessboardCornersSB)")
        ->capture_default_str();
    app->add_option("--subpix-half-window", run.points.max_subpix_half_window,
                    "Chessboard / ChArUco: largest cornerSubPix half window, pixels")
        ->capture_default_str();
    app->add_flag("--fixed-subpix-window", fixed_subpix_window,
                  "Chessboard / ChArUco: always use the largest cornerSubPix window (OpenCV's calibration sample "
                  "does; can pull edge corners off the board)");
    app->add_option("--min-charuco-corners", run.points.min_charuco_corners,
                    "ChArUco: fewest corners for an image to count")
        ->capture_default_str();
    app->add_flag("--no-cache", no_cache, "Detect every image again (ignore the detection cache)");
    if (num_threads) {
      app->add_option("--num-threads", run.num_threads, "Worker threads, 0 = all cores")->capture_default_str();
    }
  }

  // The options with the parsed names resolved; InputError naming the flag for an unknown name.
  DetectionRunOptions Resolve() const {
    DetectionRunOptions out = run;
    out.jpeg_decoder = StringToJpegDecoder(jpeg_decoder, "--jpeg-decoder");
    out.detector.refinement = StringToCornerRefinement(refinement, "--refinement");
    out.points.chessboard_method = StringToChessboardMethod(chessboard_method, "--chessboard-method");
    out.points.limit_subpix_window = !fixed_subpix_window;
    out.use_cache = !no_cache;
    return out;
  }
};

int Run(int argc, char** argv) {
  CLI::App app{"legtrack-calibrate: multi-camera calibration from views of a target (AprilTag cube, board or grid, "
               "chessboard, ChArUco). Default command: --target TARGET.yaml --images DIR --out rig.yaml; "
               "subcommands: make-target (describe and print a target), detect (detections only), compare (a rig "
               "against a reference)"};
  app.require_subcommand(0, 1);
  // The calibration (no subcommand).
  CalibrationRunInputs calib_inputs;
  CalibrationOptions calib;
  std::string calib_target, calib_images, calib_detections, calib_fixed, calib_out;
  DetectionCli calib_detection;
  bool no_covariance = false, fix_tangential = false, fix_principal_point = false;
  app.add_option("--target", calib_target, "Target YAML, as make-target writes it (required)");
  app.add_option("--images", calib_images, "Images: one sub-folder per camera, <images>/<camera>/*.png|jpg; images of one instant share a "
                 "file name across the cameras (detected, then calibrated)");
  app.add_option("--detections", calib_detections,
                 "Detections folder: read when no --images, else where detections are written "
                 "(default: <rig>_detections beside --out)");
  app.add_option("--fixed-intrinsics", calib_fixed, "rig.yaml whose cameras keep their intrinsics");
  app.add_option("--out", calib_out, "rig.yaml to write (required): the cameras' intrinsics and poses; beside it <rig>_report.yaml, "
                 "<rig>_options.yaml and per camera <rig>_coverage_<camera>.png and <rig>_uncertainty_<camera>.png");
  app.add_option("--floor-frame", calib.world.floor_frame,
                 "Frame in which the target stands on the floor: world = floor, z up (default: the target's "
                 "frame in the first camera's first view)");
  app.add_option("--reference-camera", calib.reference_camera, "Camera that roots the initialisation (default: the first camera in name order)");
  app.add_option("--frame-rate", calib.frame_rate, "Frames per second, to report cameras' time offsets in seconds (0: in frames only)")
      ->capture_default_str();
  app.add_flag("--estimate-k3", calib.intrinsics.estimate_k3, "Estimate k3 (default: fixed at 0)");
  app.add_flag("--fix-tangential", fix_tangential, "Keep p1 = p2 = 0");
  app.add_flag("--fix-principal-point", fix_principal_point, "Keep the principal point of the initialisation");
  app.add_option("--huber-px", calib.huber_scale_px, "Huber loss scale, pixels")->capture_default_str();
  app.add_option("--outlier-sigmas", calib.outlier_sigmas, "Outlier threshold, robust sigmas")->capture_default_str();
  app.add_option("--max-iterations", calib.max_iterations, "Bundle adjustment iterations per solve")
      ->capture_default_str();
  app.add_option("--num-threads", calib.num_threads, "Threads (solver and detection), 0 = all cores")
      ->capture_default_str();
  app.add_flag("--no-covariance", no_covariance, "Skip the parameter and pixel standard deviations");
  app.add_option("--min-coverage-warning", calib.min_coverage_warning,
                 "Warn when a camera's corners cover less than this fraction of its image (convex hull)")
      ->capture_default_str();
  app.add_option("--extrapolation-ratio", calib.pixel_uncertainty.max_extrapolation_ratio,
                 "Warn when a camera's pixel standard deviation from its intrinsics somewhere in its image exceeds "
                 "this multiple of its largest over the region the target was seen in (and by "
                 "--extrapolation-px)")
      ->capture_default_str();
  app.add_option("--extrapolation-px", calib.pixel_uncertainty.min_extrapolation_px,
                 "... and by more than this many pixels")
      ->capture_default_str();
  calib_detection.AddTo(&app, /*num_threads=*/false);  // detection from --images, as `detect` does
  bool quiet = false;
  app.add_flag("--quiet", quiet, "Only warnings and errors");
  app.set_version_flag("--version", VersionString());

  // make-target
  CLI::App* make = app.add_subcommand("make-target", "Write a target YAML and its printable face images");
  make->require_subcommand(1);
  std::string out_yaml;
  // One family variable per kind: each kind has its own default.
  std::string cube_family = "tag36h11", board_family = "tag36h11", grid_family = "tag36h11_border2";
  double dpi = 300;
  auto common = [&](CLI::App* sub, std::string& family_name) {
    sub->add_option("--out", out_yaml, "Target YAML to write (face PNGs go beside it)")->required();
    sub->add_option("--family", family_name, "Tag family: " + KnownTagFamilies())->capture_default_str();
    sub->add_option("--dpi", dpi, "Print resolution of the face images, dots per inch")->capture_default_str();
  };
  CubeTargetOptions cube;
  CLI::App* cube_cmd = make->add_subcommand("cube", "A cube with n x n tags on each of its six faces");
  cube_cmd->add_option("--edge", cube.edge_length, "Edge length, metres")->capture_default_str();
  cube_cmd->add_option("--tags-per-face", cube.tags_per_face, "n: n x n tags per face")->capture_default_str();
  cube_cmd->add_option("--margin", cube.margin, "White space around each tag in its cell, metres")->capture_default_str();
  cube_cmd->add_option("--first-id", cube.first_id, "Id of the first tag")->capture_default_str();
  BoardTargetOptions board;
  CLI::App* board_cmd = make->add_subcommand("board", "A flat board of rows x cols tags");
  board_cmd->add_option("--rows", board.rows, "Tag rows")->capture_default_str();
  board_cmd->add_option("--cols", board.cols, "Tag columns")->capture_default_str();
  board_cmd->add_option("--tag-size", board.tag_size, "Quad edge, metres")->capture_default_str();
  board_cmd->add_option("--spacing", board.spacing, "Gap between tags, metres")->capture_default_str();
  board_cmd->add_option("--margin", board.margin, "Sheet margin, metres")->capture_default_str();
  board_cmd->add_option("--first-id", board.first_id, "Id of the first tag (bottom-left; ids run along the rows)")
      ->capture_default_str();
  AprilGridTargetOptions grid;
  CLI::App* grid_cmd = make->add_subcommand("aprilgrid", "A Kalibr-style AprilGrid (2-bit border, corner squares)");
  grid_cmd->add_option("--rows", grid.rows, "Tag rows (Kalibr tagRows)")->capture_default_str();
  grid_cmd->add_option("--cols", grid.cols, "Tag columns (Kalibr tagCols)")->capture_default_str();
  grid_cmd->add_option("--tag-size", grid.tag_size, "Black square edge, metres")->capture_default_str();
  grid_cmd->add_option("--spacing-ratio", grid.spacing_ratio, "Gap / tag size")->capture_default_str();
  grid_cmd->add_option("--margin", grid.margin, "Sheet margin, metres")->capture_default_str();
  grid_cmd->add_option("--first-id", grid.first_id, "Id of the first tag")->capture_default_str();
  common(cube_cmd, cube_family);
  common(board_cmd, board_family);
  common(grid_cmd, grid_family);
  auto point_common = [&](CLI::App* sub) {
    sub->add_option("--out", out_yaml, "Target YAML to write (the board PNG goes beside it)")->required();
    sub->add_option("--dpi", dpi, "Print resolution of the board image, dots per inch")->capture_default_str();
  };
  ChessboardTargetOptions chess;
  CLI::App* chess_cmd = make->add_subcommand("chessboard", "A chessboard (corners identified by position)");
  chess_cmd->add_option("--inner-corners-x", chess.inner_corners_x, "Inner corners per row (OpenCV patternSize.width)")
      ->capture_default_str();
  chess_cmd->add_option("--inner-corners-y", chess.inner_corners_y, "Inner corners per column (patternSize.height)")
      ->capture_default_str();
  chess_cmd->add_option("--square-size", chess.square_size, "Square edge, metres")->capture_default_str();
  chess_cmd->add_option("--margin", chess.margin, "White sheet margin, metres")->capture_default_str();
  point_common(chess_cmd);
  CharucoTargetOptions charuco;
  CLI::App* charuco_cmd = make->add_subcommand("charuco", "A ChArUco board (OpenCV aruco; corners with ids)");
  charuco_cmd->add_option("--squares-x", charuco.squares_x, "Squares along x (columns)")->capture_default_str();
  charuco_cmd->add_option("--squares-y", charuco.squares_y, "Squares along y (rows)")->capture_default_str();
  charuco_cmd->add_option("--square-size", charuco.square_size, "Square edge, metres")->capture_default_str();
  charuco_cmd->add_option("--marker-size", charuco.marker_size, "ArUco marker edge, metres")->capture_default_str();
  charuco_cmd->add_option("--dictionary", charuco.dictionary, "OpenCV predefined dictionary: " + KnownArucoDictionaries())
      ->capture_default_str();
  charuco_cmd->add_option("--margin", charuco.margin, "White sheet margin, metres")->capture_default_str();
  point_common(charuco_cmd);

  // detect
  CLI::App* detect = app.add_subcommand("detect", "Detect the target (tags, chessboard or ChArUco corners) in <images>/<camera>/*.png|jpg");
  std::string target_path, images_dir, out_dir;
  DetectionCli detect_options;
  detect->add_option("--target", target_path, "Target YAML, as make-target writes it")->required();
  detect->add_option("--images", images_dir, "Folder with one sub-folder per camera")->required();
  detect->add_option("--out", out_dir, "Detections folder (detections.yaml/.csv, cache/)")->required();
  detect_options.AddTo(detect, /*num_threads=*/true);

  // compare
  CLI::App* compare = app.add_subcommand(
      "compare", "Compare a calibrated rig with a reference (truth) rig after a rigid alignment (calib/rig_compare.h)");
  std::string compare_reference, compare_estimate, compare_out, compare_detections;
  bool no_align = false;
  compare->add_option("reference", compare_reference, "Reference rig.yaml (e.g. a synthetic session's truth)")->required();
  compare->add_option("rig", compare_estimate, "Calibrated rig.yaml")->required();
  compare->add_option("--out", compare_out, "Report YAML to write (default: the terminal only)");
  compare->add_flag("--no-align", no_align, "Compare in the rigs' own world frames");
  compare->add_option("--detections", compare_detections,
                      "The calibration's detection folder (or its detections.yaml; a calibration writes it "
                      "next to rig.yaml as rig_detections): also compare the distortion over the region the "
                      "cameras saw the target in");

  // --quiet also after a subcommand, where a user types it last (the calibration's other options stay
  // the default command's: a subcommand given one of them says so).
  for (CLI::App* sub : {cube_cmd, board_cmd, grid_cmd, chess_cmd, charuco_cmd, detect, compare}) {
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
      cube.family = StringToTagFamily(cube_family, "--family");
      target = MakeCubeTarget(cube, dpi);
    } else if (board_cmd->parsed()) {
      board.family = StringToTagFamily(board_family, "--family");
      target = MakeBoardTarget(board, dpi);
    } else if (chess_cmd->parsed()) {
      target = MakeChessboardTarget(chess, dpi);
    } else if (charuco_cmd->parsed()) {
      target = MakeCharucoTarget(charuco, dpi);
    } else {
      grid.family = StringToTagFamily(grid_family, "--family");
      target = MakeAprilGridTarget(grid, dpi);
    }
    const Target written = WriteTargetAndImages(out_yaml, target);
    if (written.IsPointTarget()) {
      LogInfo("wrote " + out_yaml + " (" + written.kind + ", " + CountOf(written.points.size(), "corner") + ")");
    } else {
      LogInfo("wrote " + out_yaml + " (" + CountOf(written.tags.size(), "tag") + " of " +
              TagFamilyToString(written.family) + ")");
    }
    for (const PrintedFace& face : written.faces) {
      // The printed size to 0.1 mm (a ruler's reading; the YAML keeps the exact figure).
      LogInfo("  face " + face.name + ": " + face.image + ", print at " + FormatDouble(face.dpi) + " dpi = " +
              FormatDouble(std::round(face.size_m.x() * 1e4) / 10) + " x " +
              FormatDouble(std::round(face.size_m.y() * 1e4) / 10) + " mm (check with a ruler after printing)");
    }
    return 0;
  }
  if (compare->parsed()) {
    if (!compare_out.empty()) CheckOutputFile(compare_out, "--out");
    RigComparisonOptions options;
    options.align = !no_align;
    if (!compare_detections.empty()) options.observed_pixels = ObservedPixels(ReadDetections(compare_detections));
    const RigComparison c = CompareRigs(ReadRig(compare_reference), ReadRig(compare_estimate), options);
    LogInfo(c.BriefReport());
    for (const CameraComparison& cam : c.cameras) {
      char line[400];
      std::snprintf(line, sizeof(line),
                    "  %s: focal %+.4f%% %+.4f%%, principal point (%+.3f, %+.3f) px, centre %.3f mm, rotation %.4f "
                    "deg, distortion %.3f px over the whole image (largest at pixel (%.1f, %.1f))",
                    cam.camera.c_str(), 100 * cam.fx_rel, 100 * cam.fy_rel, cam.principal_px.x(), cam.principal_px.y(),
                    cam.centre_mm.norm(), cam.rotation_deg, cam.distortion_px, cam.distortion_px_at.x(),
                    cam.distortion_px_at.y());
      std::string text = line;
      if (cam.has_observed) {
        std::snprintf(line, sizeof(line), ", %.3f px over the observed region (%d pixels, hull %.0f%% of the image)",
                      cam.distortion_observed_px, cam.num_observed, 100 * cam.observed_hull_fraction);
        text += line;
      }
      LogInfo(text);
    }
    if (!compare_out.empty()) {
      WriteRigComparison(compare_out, c);
      LogInfo("wrote " + compare_out);
    }
    return 0;
  }
  if (!make->parsed() && !detect->parsed()) {
    if (calib_target.empty() || calib_out.empty() || (calib_images.empty() && calib_detections.empty())) {
      ThrowInputError("command line", "the calibration needs --target, --out and --images or --detections",
                      "legtrack-calibrate --target T.yaml --images DIR --out rig.yaml (or a subcommand: "
                      "make-target, detect, compare; see --help)");
    }
    DetectionRunOptions detection = calib_detection.Resolve();
    detection.num_threads = calib.num_threads;
    calib.compute_covariance = !no_covariance;
    calib.intrinsics.estimate_tangential = !fix_tangential;
    calib.intrinsics.estimate_principal_point = !fix_principal_point;
    calib_inputs = {calib_target, calib_images, calib_detections, calib_fixed, calib_out};
    const CalibrationResult result = RunCalibration(calib_inputs, calib, detection);
    for (const std::string& w : result.warnings) LogWarning(w);
    LogInfo(result.summary.BriefReport());
    for (const CameraReport& c : result.cameras) {
      LogInfo("  " + c.camera + ": RMS " + FormatDouble(std::round(c.rms_px * 1000) / 1000) + " px over " +
              CountOf(c.num_observations, "corner") + ", " + CountOf(c.num_posed_views, "view") +
              ", coverage " + FormatDouble(std::round(c.coverage * 1000) / 10) + " %");
    }
    for (const CameraPixelUncertainty& u : result.pixel_uncertainty) LogInfo("  " + u.BriefReport());
    if (result.wand.num_distances > 0) {
      LogInfo("  wand check: mean " + FormatDouble(std::round(result.wand.mean_abs_error_mm * 1000) / 1000) +
              " mm, worst " + FormatDouble(std::round(result.wand.max_abs_error_mm * 1000) / 1000) + " mm over " +
              CountOf(result.wand.num_distances, "distance"));
    } else {
      LogInfo("  wand check: does not apply (" + result.wand.not_applicable + ")");
    }
    LogInfo("wrote " + calib_out);
    if (!result.summary.IsSolutionUsable()) {
      LogWarning("the calibration is not usable (usable: false in the report)" +
                 std::string(result.summary.unusable_because.empty() ? ": the solver failed"
                                                                     : ": see the warnings above"));
      return kExitFailure;
    }
    return 0;
  }
  if (detect->parsed()) {
    const DetectionRunOptions run = detect_options.Resolve();
    const Target target = ReadTarget(target_path);
    DetectionRunSummary summary;
    RunDetection(target, images_dir, out_dir, run, &summary);
    LogInfo(summary.BriefReport());
    return 0;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return legtrack::RunMain([&] { return Run(argc, argv); });
}
