// Files of a calibration run: rig.yaml (core/rig_io.h), a report, per-camera coverage pictures and
// the resolved options, and the run itself (detection or detection files in, files out): the
// calibrate stage's library entry point.
//
// Beside RIG.yaml (stem S = the file name without .yaml):
//   S_report.yaml          summary, per camera / image / tag RMS, worst observations, rejected
//                          outliers, standard deviations, wand check, time offsets, warnings;
//                          the projected pixel's standard deviation from the intrinsics
//                          (calib/calibration_uncertainty.h): summary.pixel_standard_deviation
//                          {max_image_px, camera, max_observed_px} and per camera
//                          pixel_standard_deviation {max_image_px, max_image_at_px [u, v],
//                          max_image_where, max_observed_px, max_observed_at_px, max_observed_where,
//                          observed_hull_fraction, principal_point_px} (when the covariance is computed)
//   S_options.yaml         the resolved options, the inputs and the program version
//   S_coverage_<cam>.png   where the camera's corners fell, coloured by residual (green 0 px,
//                          yellow 2 sigma_robust, red >= 4); outliers as red crosses
//   S_uncertainty_<cam>.png the pixel standard deviation from the intrinsics over the image (when
//                          the covariance is computed): colour green at the image's smallest value,
//                          yellow at the camera's warning level (PixelUncertaintyWarningLevel), red
//                          at twice it; iso-lines every 1, 2 or 5 x 10^k px (4-10 of them) and at
//                          the warning level (labelled on the diagonal from the bottom-right corner,
//                          the warning level's in white); the detected
//                          corners as grey
//                          dots with their convex hull in cyan; the largest value over the image
//                          circled in magenta, over the hull marked by a cyan cross
//   S_detections/          detections.yaml/.csv and cache (when run on images rather than on detection files)
// The files are written together (core/output_transaction.h): a run that fails (a folder at one of
// the paths, a full disk) leaves none of them, and earlier files of the same names as they were.
#pragma once

#include <filesystem>
#include <string>

#include "calib/calibration.h"
#include "calib/detection_run.h"

namespace legtrack {

struct CalibrationRunInputs {
  std::filesystem::path target;            // target YAML (required)
  std::filesystem::path images;            // images/<camera>/*.png; empty: use `detections`
  std::filesystem::path detections;        // detection folder: read (no images) or written (with)
  std::filesystem::path fixed_intrinsics;  // rig.yaml whose cameras keep their intrinsics; may be empty
  std::filesystem::path out;               // RIG.yaml to write (required)
};

// The report's YAML text (layout in the file comment).
std::string CalibrationReportYaml(const CalibrationResult& result, const CalibrationOptions& options);
// The resolved options and inputs, with the program version.
std::string CalibrationOptionsYaml(const CalibrationOptions& options, const CalibrationRunInputs& inputs);

// Writes all outputs (layout above) for `result`. InputError naming the path if a folder cannot be
// written.
void WriteCalibrationOutputs(const CalibrationResult& result, const CalibrationOptions& options,
                             const CalibrationRunInputs& inputs);

// The whole run: detection (images given) or reading detection files, calibration, outputs.
// InputError: target, images or detections missing/unreadable, an output path that cannot be written
// (checked first), the calibration's errors. The detection step (with images) writes its folder (cache,
// detections files); the calibration's files appear only when all of them are written.
CalibrationResult RunCalibration(const CalibrationRunInputs& inputs, const CalibrationOptions& options,
                                 const DetectionRunOptions& detection_options = {});

}  // namespace legtrack
