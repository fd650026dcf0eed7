// The fit stage (legtrack-fit). Today its first part: the first pose of a session found from one
// frame's images (track/first_pose.h), written as the pose YAML that `legtrack-track --init` reads,
// so that tracking starts from the images alone. (The subject's shape from a scan, a static trial
// or the images, issue 19's other routes, are still to come.)
//
// Output folder (written whole or not at all: "<out>.partial" renamed at the end):
//   pose.yaml                 the first pose (model/motion_io.h WritePoseYaml), with the frame and time
//   fit.yaml                  the resolved request and options, the program version, the frame, the
//                             floor search's result, per camera the tracker's confidence, the
//                             silhouette's region score and its IoU with the segmentation, and every
//                             candidate tried (posture, heading, scores, refined pose)
//   overlays/<camera>.png     the frame with the found pose's model contour (green), the segmentation's
//                             contour (magenta) and the matched points (yellow) (track/overlay.h)
//   warnings.txt              what was left out or looks doubtful, one line each
//
// Every input is read and checked before anything is written: the rig and the session's cameras
// (each session camera in the rig), the frame (the session has it, at least two cameras have an
// image of it, each of the rig's size), the model (with a mesh), the prior when given.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "track/first_pose.h"

namespace legtrack {

class OptionVisitor;

struct FitRequest {
  std::filesystem::path session;  // session folder (session.yaml)
  std::filesystem::path rig;      // rig.yaml (world: the floor frame, z up, metres)
  std::filesystem::path model;    // subject model YAML with its mesh
  // Pose prior YAML; empty (default): the refinement runs without the prior's rows.
  std::filesystem::path prior;
  std::filesystem::path out;      // output folder
  // Session frame to search (-1: the first frame every selected camera has, else the session's first).
  int frame = -1;
  std::vector<std::string> cameras;  // names; empty: every session camera
  bool overwrite = false;            // replace an earlier run's output folder
  FirstPoseOptions first_pose;
  void Validate() const;
};
void VisitFields(FitRequest& request, OptionVisitor& visit);

struct FitSummary {
  int frame = 0;
  FirstPoseSummary first_pose;
  std::vector<std::string> warnings;
  std::filesystem::path out;
  std::string BriefReport() const;
};

// Runs the stage (file comment). InputError for any bad input, before anything is written.
FitSummary RunFit(const FitRequest& request);

}  // namespace legtrack
