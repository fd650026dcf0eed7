#include "calib/detection_run.h"

#include <algorithm>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "core/hash.h"
#include "core/log.h"
#include "core/output_transaction.h"
#include "core/parallel.h"
#include "core/text.h"

namespace legtrack {
namespace {

bool IsImageFile(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg";
}

struct Job {
  int camera = 0;
  std::filesystem::path image;
  std::string relative;   // <camera>/<file>
  std::filesystem::path cache;
  internal::CachedImage result;
  bool from_cache = false;
};

}  // namespace

void DetectionRunOptions::Validate() const {
  const DetectionRunOptions& options = *this;
  options.detector.Validate();
  options.points.Validate();
  if (options.num_threads < 0) ThrowInputError("num_threads", "must be >= 0 (0 = all cores)");
}

std::string DetectionRunSummary::BriefReport() const {
  std::ostringstream s;
  s << "detection: " << CountOf(num_cameras, "camera") << ", " << CountOf(num_images, "image") << " (" << num_detected << " detected, "
    << num_cached << " from cache), ";
  if (num_points > 0 || !board_not_found.empty()) {
    s << CountOf(num_points, "board corner") << ", board not found in " << CountOf(board_not_found.size(), "image");
  } else {
    s << CountOf(num_tags, "tag");
  }
  if (num_unknown_ids > 0) s << ", " << CountOf(num_unknown_ids, "detection") << " of ids not in the target dropped";
  return s.str();
}

Detections RunDetection(const Target& target, const std::filesystem::path& images_folder,
                        const std::filesystem::path& out_folder, const DetectionRunOptions& options,
                        DetectionRunSummary* summary_out) {
  options.Validate();
  std::error_code ec;
  if (!std::filesystem::is_directory(images_folder, ec)) {
    ThrowInputError(images_folder.string(), "images folder not found",
                    "Expected one sub-folder of images per camera: <images>/<camera_name>/*.png|jpg");
  }
  CheckOutputFolder(out_folder, "detections folder");
  // The per-image cache files, detections.yaml and .csv together at the end (or with an enclosing
  // run's files): a run that fails on its tenth image leaves no cache entry of the first nine.
  OutputTransaction transaction;
  DetectionRunSummary summary;
  Detections detections;
  detections.family = target.family;
  const bool point_target = target.IsPointTarget();
  if (point_target) {
    detections.point_target = target.kind;
    detections.detector_key = PointDetectorOptionsKey(target, options.points);
  } else {
    detections.detector_key = DetectorOptionsKey(target.family, options.detector);
  }

  std::vector<std::filesystem::path> camera_dirs;
  for (const auto& entry : std::filesystem::directory_iterator(images_folder)) {
    if (entry.is_directory()) camera_dirs.push_back(entry.path());
  }
  std::sort(camera_dirs.begin(), camera_dirs.end());
  // The same folder twice (a symbolic link to another camera's folder) would calibrate as two cameras.
  for (size_t a = 0; a < camera_dirs.size(); ++a) {
    for (size_t b = a + 1; b < camera_dirs.size(); ++b) {
      std::error_code ea, eb;
      const auto ca = std::filesystem::canonical(camera_dirs[a], ea), cb = std::filesystem::canonical(camera_dirs[b], eb);
      if (!ea && !eb && ca == cb) {
        ThrowInputError(camera_dirs[b].string(),
                        "is the same folder as " + camera_dirs[a].string() + " (both are " + ca.string() + ")",
                        "Each camera folder must hold its own camera's images: remove the link");
      }
    }
  }
  std::vector<Job> jobs;
  for (const auto& dir : camera_dirs) {
    std::vector<std::filesystem::path> images;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      if (entry.is_regular_file() && IsImageFile(entry.path())) images.push_back(entry.path());
    }
    if (images.empty()) {
      summary.warnings.push_back("camera folder " + dir.string() + " holds no .png/.jpg images: skipped");
      continue;
    }
    std::sort(images.begin(), images.end());
    CameraDetections camera;
    camera.name = dir.filename().string();
    for (const auto& image : images) {
      Job job;
      job.camera = static_cast<int>(detections.cameras.size());
      job.image = image;
      job.relative = camera.name + "/" + image.filename().string();
      job.cache = out_folder / "cache" / camera.name / (image.filename().string() + ".yaml");
      jobs.push_back(std::move(job));
    }
    detections.cameras.push_back(std::move(camera));
  }
  if (detections.cameras.empty()) {
    // Images straight in the folder are the usual mistake with a single camera.
    std::vector<std::filesystem::path> loose;
    for (const auto& entry : std::filesystem::directory_iterator(images_folder)) {
      if (entry.is_regular_file() && IsImageFile(entry.path())) loose.push_back(entry.path().filename());
    }
    std::sort(loose.begin(), loose.end());
    ThrowInputError(images_folder.string(),
                    loose.empty() ? std::string("no camera folders with images")
                                  : "no camera folders with images; its images (e.g. " + loose.front().string() +
                                        ") lie in the folder itself",
                    loose.empty() ? std::string("Expected <images>/<camera_name>/*.png|jpg")
                                  : "Move each camera's images into a sub-folder named after the camera, "
                                    "<images>/<camera_name>/*.png|jpg (one camera too: <images>/cam1/)");
  }

  const ParallelOptions parallel{.num_threads = options.num_threads > 0 ? options.num_threads : DefaultThreadCount()};
  Progress progress("detect", static_cast<int64_t>(jobs.size()), options.progress);
  // Detectors per worker, each built on the first image of that worker that needs it.
  std::vector<std::optional<TagDetector>> detectors(MaxWorkers(parallel));
  std::vector<std::optional<PointDetector>> point_detectors(MaxWorkers(parallel));
  ParallelFor(
      0, static_cast<int64_t>(jobs.size()),
      [&](int64_t index) {
        Job& job = jobs[index];
        const std::string sha = Sha256OfFile(job.image);
        internal::CachedImage cached;
        if (options.use_cache && internal::ReadCachedImage(job.cache, &cached) && cached.image_sha256 == sha &&
            cached.detector_key == detections.detector_key) {
          job.result = std::move(cached);
          job.from_cache = true;
        } else {
          const ImageU8 image = ReadGrayImage(job.image, options.jpeg_decoder);
          job.result.image_sha256 = sha;
          job.result.detector_key = detections.detector_key;
          job.result.width = image.width;
          job.result.height = image.height;
          if (point_target) {
            std::optional<PointDetector>& point_detector = point_detectors[WorkerIndex()];
            if (!point_detector) point_detector.emplace(target, options.points);
            job.result.points = point_detector->Detect(image);
          } else {
            std::optional<TagDetector>& detector = detectors[WorkerIndex()];
            if (!detector) detector.emplace(target.family, options.detector);
            job.result.tags = detector->Detect(image);
          }
          std::filesystem::create_directories(job.cache.parent_path());
          internal::WriteCachedImage(job.cache, job.result);
        }
        progress.Advance();
      },
      parallel);
  progress.Finish();

  // A copy of another camera's folder: every image file the same, by name and bytes.
  std::vector<std::vector<std::pair<std::string, std::string>>> files(detections.cameras.size());
  for (const Job& job : jobs) files[job.camera].emplace_back(job.image.filename().string(), job.result.image_sha256);
  for (size_t a = 0; a < files.size(); ++a) {
    for (size_t b = a + 1; b < files.size(); ++b) {
      if (files[a] != files[b]) continue;
      ThrowInputError((images_folder / detections.cameras[b].name).string(),
                      "holds the same " + CountOf(files[a].size(), "image") + " as " +
                          (images_folder / detections.cameras[a].name).string() + ", byte for byte (cameras '" +
                          detections.cameras[a].name + "' and '" + detections.cameras[b].name + "')",
                      "Each camera folder must hold its own camera's images: one of them is a copy; remove it");
    }
  }

  // Assemble per camera, in image order; every image of a camera must have the same size.
  std::vector<std::string> first_image(detections.cameras.size());
  for (const Job& job : jobs) {
    CameraDetections& camera = detections.cameras[job.camera];
    if (camera.image_width == 0) {
      camera.image_width = job.result.width;
      camera.image_height = job.result.height;
      first_image[job.camera] = job.relative;
    } else if (camera.image_width != job.result.width || camera.image_height != job.result.height) {
      ThrowInputError(job.image.string(),
                      "image size " + std::to_string(job.result.width) + "x" + std::to_string(job.result.height) +
                          " differs from " + std::to_string(camera.image_width) + "x" +
                          std::to_string(camera.image_height) + " of " + first_image[job.camera],
                      "All images of one camera must come from that camera at one resolution");
    }
    FrameDetections frame;
    frame.frame = job.image.stem().string();
    frame.image = job.relative;
    for (const TagDetection& tag : job.result.tags) {
      if (!options.keep_unknown_ids && target.FindTag(tag.id) < 0) {
        ++summary.num_unknown_ids;
        continue;
      }
      frame.tags.push_back(tag);
    }
    frame.points = job.result.points;
    if (point_target && frame.points.empty()) summary.board_not_found.push_back(job.relative);
    summary.num_points += static_cast<int>(frame.points.size());
    summary.num_tags += static_cast<int>(frame.tags.size());
    (job.from_cache ? summary.num_cached : summary.num_detected) += 1;
    camera.frames.push_back(std::move(frame));
  }
  summary.num_cameras = static_cast<int>(detections.cameras.size());
  summary.num_images = static_cast<int>(jobs.size());
  if (!summary.board_not_found.empty()) {
    const std::string list = Join(summary.board_not_found);
    summary.warnings.push_back("the " + target.kind + " was not found in " + std::to_string(summary.board_not_found.size()) +
                               " of " + CountOf(jobs.size(), "image") + " (left out of the calibration): " + list);
  }
  if (point_target && summary.num_points == 0) {
    summary.warnings.push_back("no " + target.kind + " corners were detected in any image");
  } else if (!point_target && summary.num_tags == 0) {
    summary.warnings.push_back("no tags of the target were detected in any image (family " +
                               TagFamilyToString(target.family) + ")");
  }
  WriteDetections(out_folder, detections);
  transaction.Commit();
  for (const auto& w : summary.warnings) LogWarning(w);
  if (summary_out != nullptr) *summary_out = summary;
  return detections;
}

}  // namespace legtrack
