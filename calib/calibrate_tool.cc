#include "calib/calibrate_tool.h"

#include <cmath>
#include <cstdio>

#include "calib/detections.h"
#include "calib/image.h"
#include "calib/rig_compare.h"
#include "calib/tag_family.h"
#include "core/cli.h"
#include "core/csv.h"
#include "core/log.h"
#include "core/option_fields.h"
#include "core/output_transaction.h"
#include "core/rig_io.h"
#include "core/text.h"

namespace legtrack {

namespace {

// The detection fields; `threads`: with their own num_threads (the calibration shares its own).
void VisitDetectionFields(DetectionRunOptions& o, OptionVisitor& v, bool threads) {
  v.Section({"detector", "AprilTag detection", "--"}, [&] { VisitFields(o.detector, v); });
  VisitChoice(v,
              {"jpeg_decoder",
               "How JPEG images are decoded: apriltag (the tag library's own decoder, as its reference "
               "detections were made) | opencv"},
              &o.jpeg_decoder, JpegDecoderToString, StringToJpegDecoder, {"apriltag", "opencv"});
  v.Section({"points", "Chessboard and ChArUco detection", "--"}, [&] { VisitFields(o.points, v); });
  v.Field({"use_cache", "Detect every image again (ignore the detection cache)", "!--no-cache"}, &o.use_cache);
  v.Field({"keep_unknown_ids", "Keep detections of ids the target does not contain", kNoFlag}, &o.keep_unknown_ids);
  if (threads) v.Field({"num_threads", "Worker threads, 0 = all cores"}, &o.num_threads);
}

// A number to `digits` decimals, as the terminal lines show it.
std::string Rounded(double value, double scale) { return FormatDouble(std::round(value * scale) / scale); }

}  // namespace

void VisitFields(DetectorOptions& o, OptionVisitor& v) {
  v.Field({"decimation",
           "Tags: quad search decimation (>= 1): 2 is faster, 1 finds smaller tags (on the demo's 640x480 cube "
           "views 855 tags against 583 at 2)"},
          &o.decimation);
  v.Field({"blur", "Tags: quad search blur sigma, pixels"}, &o.blur);
  v.Field({"refine_edges", "Tags: snap edges to gradients"}, &o.refine_edges);
  v.Field({"decode_sharpening", "Tags: decode sharpening", kNoFlag}, &o.decode_sharpening);
  v.Field({"max_hamming", "Tags: corrected bits accepted (0..2; fewer: fewer false tags, more missed)"},
          &o.max_hamming);
  VisitChoice(v,
              {"refinement",
               "Tags: corner refinement, none (the library's corners) | edgelines (sub-pixel corners from each "
               "tag's four edge lines: more accurate, slower)"},
              &o.refinement, CornerRefinementToString, StringToCornerRefinement, {"none", "edgelines"});
  v.Field({"edge_search_px", "Tags: edge-line refinement search distance, pixels", kNoFlag}, &o.edge_search_px);
}

void VisitFields(PointDetectorOptions& o, OptionVisitor& v) {
  VisitChoice(v, {"chessboard_method", "Chessboards: classic (findChessboardCorners) | sb (findChessboardCornersSB)"},
              &o.chessboard_method, ChessboardMethodToString, StringToChessboardMethod, {"classic", "sb"});
  v.Field({"max_subpix_half_window", "Chessboard / ChArUco: largest cornerSubPix half window, pixels",
           "--subpix-half-window"},
          &o.max_subpix_half_window);
  v.Field({"limit_subpix_window",
           "Chessboard / ChArUco: always use the largest cornerSubPix window (OpenCV's calibration sample does; "
           "can pull edge corners off the board)",
           "!--fixed-subpix-window"},
          &o.limit_subpix_window);
  v.Field({"min_charuco_corners", "ChArUco: fewest corners for an image to count"}, &o.min_charuco_corners);
}

void VisitFields(DetectionRunOptions& o, OptionVisitor& v) { VisitDetectionFields(o, v, /*threads=*/true); }

void VisitFields(CalibrationOptions& o, OptionVisitor& v) {
  v.Field({"floor_frame",
           "Frame in which the target stands on the floor: world = floor, z up (default: the target's frame in "
           "the first camera's first view)",
           "--floor-frame"},
          &o.world.floor_frame);
  v.Field({"reference_camera", "Camera that roots the initialisation (default: the first camera in name order)"},
          &o.reference_camera);
  v.Field({"frame_rate", "Frames per second, to report cameras' time offsets in seconds (0: in frames only)"},
          &o.frame_rate);
  v.Field({"estimate_k3", "Estimate k3 (default: fixed at 0)", "--estimate-k3"}, &o.intrinsics.estimate_k3);
  v.Field({"estimate_tangential", "Keep p1 = p2 = 0", "!--fix-tangential"}, &o.intrinsics.estimate_tangential);
  v.Field({"estimate_radial", "Estimate k1, k2", kNoFlag}, &o.intrinsics.estimate_radial);
  v.Field({"estimate_principal_point", "Keep the principal point of the initialisation", "!--fix-principal-point"},
          &o.intrinsics.estimate_principal_point);
  v.Field({"min_face_tags", "Fewest tags of a face for its pose", kNoFlag}, &o.min_face_tags);
  v.Field({"min_pnp_tags", "Fewest tags for a view's pose", kNoFlag}, &o.min_pnp_tags);
  v.Field({"min_planar_views", "Fewest planar views for a camera's initial intrinsics", kNoFlag}, &o.min_planar_views);
  v.Field({"max_planar_views", "Most planar views for a camera's initial intrinsics", kNoFlag}, &o.max_planar_views);
  v.Field({"huber_scale_px", "Huber loss scale, pixels", "--huber-px"}, &o.huber_scale_px);
  v.Field({"outlier_sigmas", "Outlier threshold, robust sigmas"}, &o.outlier_sigmas);
  v.Field({"min_outlier_px", "Smallest outlier threshold, pixels", kNoFlag}, &o.min_outlier_px);
  v.Field({"max_iterations", "Bundle adjustment iterations per solve"}, &o.max_iterations);
  v.Field({"function_tolerance", "Solver function tolerance", kNoFlag}, &o.function_tolerance);
  v.Field({"parameter_tolerance", "Solver parameter tolerance", kNoFlag}, &o.parameter_tolerance);
  v.Field({"num_threads", "Threads (solver and detection), 0 = all cores"}, &o.num_threads);
  v.Field({"compute_covariance", "Skip the parameter and pixel standard deviations", "!--no-covariance"},
          &o.compute_covariance);
  v.Field({"num_worst_observations", "Worst observations listed in the report", kNoFlag}, &o.num_worst_observations);
  v.Field({"time_offset_sigmas", "Time-offset check threshold, sigmas", kNoFlag}, &o.time_offset_sigmas);
  v.Field({"min_time_offset_frames", "Smallest time offset reported, frames", kNoFlag}, &o.min_time_offset_frames);
  v.Field({"min_views_warning", "Warn when a camera has fewer posed views", kNoFlag}, &o.min_views_warning);
  v.Field({"min_coverage_warning",
           "Warn when a camera's corners cover less than this fraction of its image (convex hull)"},
          &o.min_coverage_warning);
  v.Field({"max_extrapolation_ratio",
           "Warn when a camera's pixel standard deviation from its intrinsics somewhere in its image exceeds this "
           "multiple of its largest over the region the target was seen in (and by --extrapolation-px)",
           "--extrapolation-ratio"},
          &o.pixel_uncertainty.max_extrapolation_ratio);
  v.Field({"min_extrapolation_px", "... and by more than this many pixels", "--extrapolation-px"},
          &o.pixel_uncertainty.min_extrapolation_px);
}

void VisitFields(CalibrateCommandOptions& o, OptionVisitor& v) {
  VisitFields(o.calibration, v);
  // The detection's fields at the top, as `detect` has them, so both name a field alike.
  VisitDetectionFields(o.detection, v, /*threads=*/false);
}

DetectionRunOptions CalibrateCommandOptions::ResolvedDetection() const {
  DetectionRunOptions out = detection;
  out.num_threads = calibration.num_threads;
  return out;
}

namespace {

void VisitTagFamily(OptionVisitor& v, TagFamily* family) {
  VisitChoice(v, {"family", "Tag family: " + KnownTagFamilies()}, family, TagFamilyToString, StringToTagFamily);
}

}  // namespace

void VisitFields(CubeTargetOptions& o, OptionVisitor& v) {
  v.Field({"edge_length", "Edge length, metres", "--edge"}, &o.edge_length);
  v.Field({"tags_per_face", "n: n x n tags per face"}, &o.tags_per_face);
  v.Field({"margin", "White space around each tag in its cell, metres"}, &o.margin);
  VisitTagFamily(v, &o.family);
  v.Field({"first_id", "Id of the first tag"}, &o.first_id);
}

void VisitFields(BoardTargetOptions& o, OptionVisitor& v) {
  v.Field({"rows", "Tag rows"}, &o.rows);
  v.Field({"cols", "Tag columns"}, &o.cols);
  v.Field({"tag_size", "Quad edge, metres"}, &o.tag_size);
  v.Field({"spacing", "Gap between tags, metres"}, &o.spacing);
  v.Field({"margin", "Sheet margin, metres"}, &o.margin);
  VisitTagFamily(v, &o.family);
  v.Field({"first_id", "Id of the first tag (bottom-left; ids run along the rows)"}, &o.first_id);
}

void VisitFields(AprilGridTargetOptions& o, OptionVisitor& v) {
  v.Field({"rows", "Tag rows (Kalibr tagRows)"}, &o.rows);
  v.Field({"cols", "Tag columns (Kalibr tagCols)"}, &o.cols);
  v.Field({"tag_size", "Black square edge, metres"}, &o.tag_size);
  v.Field({"spacing_ratio", "Gap / tag size"}, &o.spacing_ratio);
  v.Field({"margin", "Sheet margin, metres"}, &o.margin);
  VisitTagFamily(v, &o.family);
  v.Field({"first_id", "Id of the first tag"}, &o.first_id);
}

void VisitFields(ChessboardTargetOptions& o, OptionVisitor& v) {
  v.Field({"inner_corners_x", "Inner corners per row (OpenCV patternSize.width)"}, &o.inner_corners_x);
  v.Field({"inner_corners_y", "Inner corners per column (patternSize.height)"}, &o.inner_corners_y);
  v.Field({"square_size", "Square edge, metres"}, &o.square_size);
  v.Field({"margin", "White sheet margin, metres"}, &o.margin);
}

void VisitFields(CharucoTargetOptions& o, OptionVisitor& v) {
  v.Field({"squares_x", "Squares along x (columns)"}, &o.squares_x);
  v.Field({"squares_y", "Squares along y (rows)"}, &o.squares_y);
  v.Field({"square_size", "Square edge, metres"}, &o.square_size);
  v.Field({"marker_size", "ArUco marker edge, metres"}, &o.marker_size);
  v.Field({"dictionary", "OpenCV predefined dictionary: " + KnownArucoDictionaries()}, &o.dictionary);
  v.Field({"margin", "White sheet margin, metres"}, &o.margin);
}

int CalibrateCommand(const CalibrationRunInputs& inputs, const CalibrateCommandOptions& options) {
  const CalibrationResult result = RunCalibration(inputs, options.calibration, options.ResolvedDetection());
  for (const std::string& w : result.warnings) LogWarning(w);
  LogInfo(result.summary.BriefReport());
  for (const CameraReport& c : result.cameras) {
    LogInfo("  " + c.camera + ": RMS " + Rounded(c.rms_px, 1000) + " px over " +
            CountOf(c.num_observations, "corner") + ", " + CountOf(c.num_posed_views, "view") + ", coverage " +
            FormatDouble(std::round(c.coverage * 1000) / 10) + " %");
  }
  for (const CameraPixelUncertainty& u : result.pixel_uncertainty) LogInfo("  " + u.BriefReport());
  if (result.wand.num_distances > 0) {
    LogInfo("  wand check: mean " + Rounded(result.wand.mean_abs_error_mm, 1000) + " mm, worst " +
            Rounded(result.wand.max_abs_error_mm, 1000) + " mm over " +
            CountOf(result.wand.num_distances, "distance"));
  } else {
    LogInfo("  wand check: does not apply (" + result.wand.not_applicable + ")");
  }
  LogInfo("wrote " + inputs.out.string());
  if (!result.summary.IsSolutionUsable()) {
    LogWarning("the calibration is not usable (usable: false in the report)" +
               std::string(result.summary.unusable_because.empty() ? ": the solver failed"
                                                                   : ": see the warnings above"));
    return kExitFailure;
  }
  return 0;
}

void MakeTargetCommand(const Target& target, const std::filesystem::path& out_yaml) {
  const Target written = WriteTargetAndImages(out_yaml, target);
  if (written.IsPointTarget()) {
    LogInfo("wrote " + out_yaml.string() + " (" + written.kind + ", " + CountOf(written.points.size(), "corner") +
            ")");
  } else {
    LogInfo("wrote " + out_yaml.string() + " (" + CountOf(written.tags.size(), "tag") + " of " +
            TagFamilyToString(written.family) + ")");
  }
  for (const PrintedFace& face : written.faces) {
    // The printed size to 0.1 mm (a ruler's reading; the YAML keeps the exact figure).
    LogInfo("  face " + face.name + ": " + face.image + ", print at " + FormatDouble(face.dpi) + " dpi = " +
            FormatDouble(std::round(face.size_m.x() * 1e4) / 10) + " x " +
            FormatDouble(std::round(face.size_m.y() * 1e4) / 10) + " mm (check with a ruler after printing)");
  }
}

namespace {

// One camera's line of the comparison.
std::string CameraComparisonLine(const CameraComparison& cam) {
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
  return text;
}

}  // namespace

void CompareCommand(const CompareCommandInputs& inputs) {
  if (!inputs.out.empty()) CheckOutputFile(inputs.out, "--out");
  RigComparisonOptions options;
  options.align = inputs.align;
  if (!inputs.detections.empty()) options.observed_pixels = ObservedPixels(ReadDetections(inputs.detections));
  const RigComparison c = CompareRigs(ReadRig(inputs.reference), ReadRig(inputs.rig), options);
  LogInfo(c.BriefReport());
  for (const CameraComparison& cam : c.cameras) LogInfo(CameraComparisonLine(cam));
  if (!inputs.out.empty()) {
    WriteRigComparison(inputs.out, c);
    LogInfo("wrote " + inputs.out.string());
  }
}

void DetectCommand(const std::filesystem::path& target, const std::filesystem::path& images,
                   const std::filesystem::path& out_dir, const DetectionRunOptions& options) {
  const Target read = ReadTarget(target);
  DetectionRunSummary summary;
  RunDetection(read, images, out_dir, options, &summary);
  LogInfo(summary.BriefReport());
}

void ImportCommand(const std::filesystem::path& from, const std::filesystem::path& out,
                   const RigImportOptions& options) {
  CheckOutputFile(out, "--out");
  const Rig rig = ImportRig(from, options);
  OutputTransaction transaction;
  WriteRig(out, rig);
  transaction.Commit();
  LogInfo("imported " + CountOf(rig.cameras.size(), "camera") + " (" + Join(rig.CameraNames()) + ") from " +
          from.string() + "; wrote " + out.string());
  for (const Camera& c : rig.cameras) {
    LogInfo("  " + c.name + ": " + std::to_string(c.width) + "x" + std::to_string(c.height) + " px, f = " +
            Rounded(c.fx, 10) + " px, centre at " + Rounded(c.CentreInWorld().x(), 1000) + ", " +
            Rounded(c.CentreInWorld().y(), 1000) + ", " + Rounded(c.CentreInWorld().z(), 1000) + " m");
  }
}

}  // namespace legtrack
