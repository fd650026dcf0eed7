// The fit stage (legtrack-fit): the subject model, by one of its routes (track/fit_model.h), and with a
// session the first pose of the session found for that model from one frame's images
// (track/first_pose.h), written as the pose YAML that `legtrack-track --init` reads, so that tracking
// starts from the fit's output alone.
//
// The model's route (exactly one):
//   --model SUBJECT.yaml   the given model (needs --session: nothing else to fit)
//   --static TRIAL         a static marker trial (.c3d or .trc), scaled as legtrack-convert scales
//                          (--marker-set, else the shipped set the trial matches; --mass, else the
//                          trial's PROCESSING:Bodymass, else the default, with a warning); checked to be
//                          a standing static trial (FitModelOptions)
//   --height H             with a session only: the generated model for that height (and --mass)
//   --scan SCAN            a surface scan (PLY or PCD, model/scan_fit.h), the model registered to it
//                          from --model or the generated model for --height (default 1.75 m); its
//                          units and up axis checked (--scan-units, --scan-up-axis to convert)
// With --session and --rig the first pose is then found for the model; without, only the model is fitted.
// With a session and --refine-shape the model's lengths and girths are then refined from that frame's
// images (track/shape_fit.h, from the found pose) and the first pose found again for the refined model.
//
// Output folder (written whole or not at all: "<out>.partial" renamed at the end):
//   subject.yaml, subject.ply the subject model (model/model_io.h; what `legtrack-track --model` reads)
//   fit.yaml                  the resolved request and options, the program version, the model's route,
//                             source, height and mass (and where the mass came from), its segment
//                             lengths and girths; for the static route the scaling's residuals (static
//                             RMS and largest marker error, landmark RMS, the methods used) and the
//                             standing check; with a session the frame, the floor search's result, the
//                             first pose, per camera the tracker's confidence, the silhouette's region
//                             score and its IoU with the segmentation, the people the person detector
//                             found and the best one's overlap, and every candidate tried
//   scan_fit.png              (scan route) the fitted mesh over the scan, front and side, the points
//                             coloured by their distance to it (model/scan_fit_outputs.h); fit.yaml's
//                             model section holds the scan fit's summary under `scan`
//   pose.yaml                 (with a session) the first pose (model/motion_io.h WritePoseYaml), with
//                             the frame and time
//   overlays/<camera>.png     (with a session) the frame with the found pose's model contour (green),
//                             the segmentation's contour (magenta) and the matched points (yellow)
//   warnings.txt              what was left out or looks doubtful, one line each
//
// Every input is read and checked before anything is written: the request (one route, the fields'
// ranges), the rig and the session's cameras (each session camera in the rig), the frame (the
// session has it, at least two cameras have an image of it, each of the rig's size), the model (with
// a mesh) or the static trial, the prior when given.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "capture/scaling.h"
#include "track/first_pose.h"
#include "track/shape_fit.h"
#include "model/scan_fit_outputs.h"
#include "track/fit_model.h"

namespace legtrack {

class OptionVisitor;

struct FitRequest {
  // The subject model's route: exactly one of `scan` (with `model` or `height` as its start),
  // `static_trial`, `model` and (with a session) `height`.
  std::filesystem::path model;         // subject model YAML with its mesh; empty: none
  std::filesystem::path static_trial;  // static marker trial (.c3d or .trc); empty: none
  // Surface scan (PLY or PCD): the scan route; empty (default): none.
  std::filesystem::path scan;
  // Static route: a shipped marker set's name or a YAML file; empty (default): the shipped set the
  // trial matches (as legtrack-convert).
  std::string marker_set;
  // Standing height, m, of the generated model (session only); 0 (default): none. Range (0.5, 2.5).
  double height = 0.0;
  // Body mass, kg, for the girths (static and generated routes); 0 (default): the static trial's,
  // else ScalingOptions::body_mass (70 kg), with a warning. Range (10, 300].
  double mass = 0.0;
  std::filesystem::path session;  // session folder (session.yaml); empty: fit the model only
  std::filesystem::path rig;      // rig.yaml (world: the floor frame, z up, metres); with a session
  // Pose prior YAML; empty (default): the refinement runs without the prior's rows.
  std::filesystem::path prior;
  std::filesystem::path out;      // output folder
  // Session frame to search (-1: the first frame every selected camera has, else the session's first).
  int frame = -1;
  std::vector<std::string> cameras;  // names; empty: every session camera
  bool overwrite = false;            // replace an earlier run's output folder
  RecordingReadOptions read;         // how the static trial is read (up axis and units from the file)
  ScalingOptions scaling;            // the static route's scaling (legtrack-convert's flags)
  FitModelOptions static_checks;     // the static route's standing check
  ScanFitOptions scan_fit;           // the scan route's fit (model/scan_fit.h)
  ScanFitPictureOptions scan_picture;  // its picture, scan_fit.png
  // With a session: refine the model's shape from the searched frame's images after its first pose
  // (track/shape_fit.h), then find the first pose again for the refined model. Default false: the
  // route's model as it is (the images refine sizes well, proportions only from the start's).
  bool refine_shape = false;
  ShapeFitOptions shape_fit;
  // The refined shape is kept unless the model's silhouette overlaps the segmentation less after the
  // fit than before, on average over the cameras, by more than this (in [0, 1]); then the route's
  // model is written, with a warning. Default 0.1: a fit that ran away. On the simulated sessions
  // the overlap stays within 0.01 (the segmentation also takes in the arms); on the real footage the
  // girths grew 5% and the overlap fell from 0.96 to 0.90, and tracking from that model was as good
  // as from the keypoint-sized one (docs/VALIDATION.md "Shape from the images"), so a fall that
  // size is kept.
  double shape_fit_max_iou_drop = 0.1;
  FirstPoseOptions first_pose;
  // InputError "FitRequest.<field> = <value>: <rule>": no route or two, a field out of range, a field
  // its route does not use, a session without a rig; then the used sections' own Validate.
  void Validate() const;
  ModelRoute Route() const;  // the route of a valid request
};
void VisitFields(FitRequest& request, OptionVisitor& visit);

struct FitSummary {
  ModelRoute route = ModelRoute::kGiven;
  SegmentLengths lengths;                // of the written model
  std::optional<ScalingSummary> scaling;  // static route
  bool has_pose = false;                 // a session was given: frame and first_pose are set
  int frame = 0;
  FirstPoseSummary first_pose;
  std::optional<ShapeFitSummary> shape;  // with refine_shape
  bool shape_kept = false;               // the refined shape was kept (see shape_fit_max_iou_drop)
  std::vector<std::string> warnings;
  std::filesystem::path out;
  std::string BriefReport() const;
};

// Runs the stage (file comment). InputError for any bad input, before anything is written.
FitSummary RunFit(const FitRequest& request);

}  // namespace legtrack
