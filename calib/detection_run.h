// Detection over a folder of camera folders, with a per-image cache.
//
// Input layout (DESIGN.md): `images/<camera_name>/*.png|*.jpg|*.jpeg`; every sub-folder is a camera.
// Each image's detections are cached in `out/cache/<camera>/<image file>.yaml` together with the
// SHA-256 of the image's bytes and the detector's option key: a rerun with the same image and options
// reads the cache instead of detecting, a changed image or changed options detects again.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "calib/detections.h"
#include "calib/detector.h"
#include "calib/image.h"
#include "calib/point_detector.h"
#include "calib/target.h"
#include "core/progress.h"

namespace legtrack {

struct DetectionRunOptions {
  DetectorOptions detector;           // tag targets
  PointDetectorOptions points;        // chessboard / ChArUco targets (calib/point_detector.h)
  // How JPEGs are decoded (calib/image.h); the AprilTag library's decoder by default, as the upstream
  // references were made.
  JpegDecoder jpeg_decoder = JpegDecoder::kAprilTag;
  // Worker threads over images; 0 = core/parallel.h DefaultThreadCount() (LEGTRACK_THREADS, else
  // every core). Each worker owns one detector.
  int num_threads = 0;
  // Read per-image cache files whose image hash and detector key match. Off: detect everything
  // (the cache is still rewritten).
  bool use_cache = true;
  // Keep detections of ids the target does not contain (other tags in the scene). Off by default:
  // they are counted in the summary and dropped.
  bool keep_unknown_ids = false;
  ProgressOptions progress;

  // Throws InputError naming the field when an option is out of range.
  void Validate() const;
};

struct DetectionRunSummary {
  int num_cameras = 0;
  int num_images = 0;
  int num_detected = 0;   // images run through the detector
  int num_cached = 0;     // images read from the cache
  int num_tags = 0;       // tags kept
  int num_unknown_ids = 0;
  int num_points = 0;     // point targets: chessboard / ChArUco corners kept
  // Point targets: images (<camera>/<file>) in which the board was not found (a chessboard not fully
  // found, a ChArUco board with too few corners). They stay in the detections with no points and are
  // named in a warning.
  std::vector<std::string> board_not_found;
  std::vector<std::string> warnings;  // things a user can act on (camera without images, ...)
  std::string BriefReport() const;
};

// Detects tags of `target.family` (or the chessboard / ChArUco corners of a point target) in every image, writes the cache and then detections.yaml/.csv to
// `out_folder`. InputError: images folder missing or without camera folders, an unreadable image
// (named). On error nothing but complete cache files is written.
Detections RunDetection(const Target& target, const std::filesystem::path& images_folder,
                        const std::filesystem::path& out_folder, const DetectionRunOptions& options,
                        DetectionRunSummary* summary = nullptr);

}  // namespace legtrack
