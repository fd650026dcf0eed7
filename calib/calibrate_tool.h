// The library side of legtrack-calibrate: each command's options as declared fields
// (core/option_fields.h), read from the command line or a YAML file alike, and one call per command,
// so that the executable only parses its command line and tests run the same code.
#pragma once

#include <filesystem>

#include "calib/calibration.h"
#include "calib/calibration_io.h"
#include "calib/detection_run.h"
#include "calib/point_target.h"
#include "calib/rig_import.h"
#include "calib/target_generator.h"

namespace legtrack {

class OptionVisitor;

void VisitFields(DetectorOptions& options, OptionVisitor& visit);
void VisitFields(PointDetectorOptions& options, OptionVisitor& visit);
void VisitFields(DetectionRunOptions& options, OptionVisitor& visit);  // detector, points, decoding, threads
void VisitFields(CalibrationOptions& options, OptionVisitor& visit);
void VisitFields(CubeTargetOptions& options, OptionVisitor& visit);
void VisitFields(BoardTargetOptions& options, OptionVisitor& visit);
void VisitFields(AprilGridTargetOptions& options, OptionVisitor& visit);
void VisitFields(ChessboardTargetOptions& options, OptionVisitor& visit);
void VisitFields(CharucoTargetOptions& options, OptionVisitor& visit);

// The calibration's options (the default command): the solver's, and the detector's for images,
// which uses the calibration's thread count (ResolvedDetection).
struct CalibrateCommandOptions {
  CalibrationOptions calibration;
  DetectionRunOptions detection;
  // The detection options with the calibration's num_threads.
  DetectionRunOptions ResolvedDetection() const;
};
void VisitFields(CalibrateCommandOptions& options, OptionVisitor& visit);

// Calibrates (RunCalibration) and logs the report: warnings, per camera RMS, views and coverage, the
// pixel uncertainty, the wand check. 0, or kExitFailure when the calibration is not usable.
int CalibrateCommand(const CalibrationRunInputs& inputs, const CalibrateCommandOptions& options);

// Writes the target YAML and its printable faces (WriteTargetAndImages) and logs each face's printed
// size.
void MakeTargetCommand(const Target& target, const std::filesystem::path& out_yaml);

struct CompareCommandInputs {
  std::filesystem::path reference;   // reference rig.yaml (e.g. a synthetic session's truth)
  std::filesystem::path rig;         // calibrated rig.yaml
  std::filesystem::path out;         // report YAML; empty: the terminal only
  std::filesystem::path detections;  // the calibration's detections (optional): the observed region
  bool align = true;                 // compare after a rigid alignment (false: in the rigs' own frames)
};
// Compares the rigs (CompareRigs), logs one line per camera and writes the report when asked.
void CompareCommand(const CompareCommandInputs& inputs);

// Detects the target in images/<camera>/* into out_dir (RunDetection) and logs the summary.
void DetectCommand(const std::filesystem::path& target, const std::filesystem::path& images,
                   const std::filesystem::path& out_dir, const DetectionRunOptions& options);

// Imports another tool's rig file (ImportRig: Anipose / Pose2Sim TOML, Qualisys .qca.txt) and writes it
// as rig.yaml; the file is read and validated, and `out` checked, before anything is written.
void ImportCommand(const std::filesystem::path& from, const std::filesystem::path& out,
                   const RigImportOptions& options);

}  // namespace legtrack
