// Detections: the cache and exchange format between detection and calibration (DESIGN.md).
//
// A detection folder holds
//   detections.yaml            all cameras and frames (the exchange file; a calibration can start
//                              from it alone)
//   detections.csv             the same tags flat, one row per tag, for pandas / spreadsheets:
//                              camera,frame,tag_id,hamming,decision_margin,x0,y0,x1,y1,x2,y2,x3,y3
//   cache/<camera>/<image file name>.yaml   one file per image (the per-image cache)
// Corners are pixels in OpenCV's convention (centres at integer coordinates), in the library's
// order (bottom-left, bottom-right, top-right, top-left of the upright tag; calib/tag_family.h).
//
// detections.yaml:
//   format: legtrack-detections-1
//   family: tag36h11
//   detector: "<DetectorOptionsKey>"
//   pixel_convention: opencv
//   cameras:
//     - name: cam0
//       image_size: [1280, 1024]
//       frames:
//         - frame: "000001"              # image file stem
//           image: cam0/000001.png       # relative to the images folder
//           tags:
//             - {id: 3, hamming: 0, decision_margin: 61.2, corners: [[x, y], [x, y], [x, y], [x, y]]}
// Point targets (chessboard, ChArUco: calib/point_target.h) write `target: chessboard|charuco` instead
// of `family`, and per frame `points: [[id, x, y], ...]` (tags: []); detections.csv then holds
//   camera,frame,point_id,x,y
// A frame without points is an image in which the board was not found (kept, so it is named).
// Python: yaml.safe_load(open("detections.yaml")), or pandas.read_csv("detections.csv").
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "calib/detector.h"
#include "calib/point_detector.h"
#include "calib/tag_family.h"

namespace legtrack {

struct FrameDetections {
  std::string frame;   // image file stem: frames are matched across cameras by this name
  std::string image;   // path relative to the images folder
  std::vector<TagDetection> tags;
  std::vector<PointDetection> points = {};  // point targets only, sorted by id

  bool operator==(const FrameDetections& other) const = default;
};

struct CameraDetections {
  std::string name;
  int image_width = 0;
  int image_height = 0;
  std::vector<FrameDetections> frames;  // sorted by frame name

  bool operator==(const CameraDetections& other) const = default;
};

struct Detections {
  TagFamily family = TagFamily::kTag36h11;  // tag targets
  // Point targets: "chessboard" or "charuco" (calib/point_target.h); empty for tag targets.
  std::string point_target;
  std::string detector_key;  // DetectorOptionsKey of the run
  std::vector<CameraDetections> cameras;  // sorted by name

  int NumTags() const;
  int NumPoints() const;
  bool operator==(const Detections& other) const = default;
};

// Writes detections.yaml and detections.csv into `folder` atomically (each file complete or absent).
void WriteDetections(const std::filesystem::path& folder, const Detections& detections);
// Reads `folder`/detections.yaml (or a path to the YAML itself). InputError with file:line:col.
Detections ReadDetections(const std::filesystem::path& folder_or_file);

namespace internal {
// One image's cache file (used by calib/detection_run.cc).
struct CachedImage {
  std::string image_sha256;
  std::string detector_key;
  int width = 0, height = 0;
  std::vector<TagDetection> tags;
  std::vector<PointDetection> points;
};
void WriteCachedImage(const std::filesystem::path& path, const CachedImage& cached);
// False when the file is missing or unreadable as a cache file (then the image is detected again).
bool ReadCachedImage(const std::filesystem::path& path, CachedImage* cached);
}  // namespace internal

}  // namespace legtrack
