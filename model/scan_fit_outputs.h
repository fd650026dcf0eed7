// What the scan fit writes (model/scan_fit.h): the subject model, the fitted pose, the summary and the
// picture of the fitted mesh over the scan. The fit stage (legtrack-fit --scan) writes them into its
// own staged output folder; RunScanFit does the whole route on its own.
#pragma once

#include <filesystem>
#include <string>

#include "model/leg_model.h"
#include "model/scan_fit.h"

namespace YAML {
class Emitter;
}

namespace legtrack {

class OptionVisitor;

struct ScanFitPictureOptions {
  // Size of each of the two panels (front view, side view from the subject's right), pixels, in
  // [64, 4096].
  int panel_width = 400;
  int panel_height = 600;
  int supersample = 2;      // the mesh's anti-aliasing (render/picture.h), in [1, 8]
  int max_points = 60000;   // scan points drawn at most (evenly strided), >= 1
  // Residual colours (point-to-surface distance, m, 0 < good < fair < poor): green below `good`,
  // yellow below `fair`, orange below `poor`, red above; outliers magenta, floor points blue.
  double good = 0.001;
  double fair = 0.003;
  double poor = 0.01;
  bool legend = true;  // a legend strip under the panels

  void Validate() const;  // InputError "ScanFitPictureOptions.<field> = <value>: <rule>"
};
void VisitFields(ScanFitPictureOptions& options, OptionVisitor& visit);

// The picture: the fitted subject posed at the fit's pose, from the front and from its right side
// (both relative to its fitted heading), with the scan's points drawn over it far to near, coloured
// by their distance to the fitted surface. Written atomically as PNG.
void WriteScanFitPicture(const ScanFitResult& fit, const std::filesystem::path& png_path,
                         const ScanFitPictureOptions& options = {});

// The summary as a YAML map (the counts, conversion, costs, residuals, per segment, warnings) into a
// caller's emitter, e.g. under the fit stage's fit.yaml key `scan`.
void EmitScanFitSummary(YAML::Emitter& out, const ScanFitSummary& summary);

// Writes into the existing folder `dir` (the caller's staging folder or OutputTransaction):
//   subject.yaml + subject.ply  the subject's model (model/model_io.h WriteLegModel)
//   scan_pose.yaml              the fitted pose (model/motion_io.h WritePoseYaml; the pose
//                               `legtrack-track --init` reads when the scan is taken in the lab frame)
//   scan_fit.yaml               the summary (EmitScanFitSummary under `scan_fit`) and the program version
//   scan_fit.png                WriteScanFitPicture (unless `picture` is false)
void WriteScanFitOutputs(const ScanFitResult& fit, const std::filesystem::path& dir, bool picture = true,
                         const ScanFitPictureOptions& picture_options = {});

// The route on its own: every option, the model and the output folder checked, the scan read and
// fitted, then the folder `out` written whole or not at all (core/output_transaction.h
// StagedOutputFolder, "<out>.partial" renamed at the end; an earlier run's folder replaced only with
// `overwrite`). InputError before anything is written for any bad input.
struct ScanFitRequest {
  std::filesystem::path scan;   // PLY or PCD
  std::filesystem::path model;  // the model YAML to start from (with its mesh)
  std::filesystem::path out;    // output folder
  bool overwrite = false;
  bool picture = true;
  ScanFitOptions fit;
  ScanFitPictureOptions picture_options;
};
ScanFitSummary RunScanFit(const ScanFitRequest& request);

}  // namespace legtrack
