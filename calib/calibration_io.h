// Files of a calibration run: rig.yaml (core/rig_io.h), a report, per-camera coverage pictures and
// the resolved options, and the run itself (detection or detection files in, files out) that
// `legtrack-calibrate --target T --images DIR --out RIG.yaml` calls.
//
// Beside RIG.yaml (stem S = the file name without .yaml):
//   S_report.yaml          summary, per camera / image / tag RMS, worst observations, rejected
//                          outliers, standard deviations, wand check, time offsets, warnings
//   S_options.yaml         the resolved options, the inputs and the program version
//   S_coverage_<cam>.png   where the camera's corners fell, coloured by residual (green 0 px,
//                          yellow 2 sigma_robust, red >= 4); outliers as red crosses
//   S_detections/          detections.yaml/.csv and cache (when run on images without --detections)
// Every file is written atomically; rig.yaml last, so its presence means the run completed.
#pragma once

#include <filesystem>
#include <string>

#include "calib/calibration.h"
#include "calib/detection_run.h"

namespace legtrack::calib {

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
// InputError: target, images or detections missing/unreadable, the calibration's errors; nothing is
// written but detection cache files before the calibration has succeeded.
CalibrationResult RunCalibration(const CalibrationRunInputs& inputs, const CalibrationOptions& options,
                                 const DetectionRunOptions& detection_options = {});

}  // namespace legtrack::calib
