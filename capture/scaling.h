// Subject scaling from a static trial: joint centres from anatomical landmarks, segment lengths, the
// static pose, and every marker's offset in its segment frame, giving a subject model (model/leg_model.h,
// stored with model/model_io.h WriteLegModel) that the inverse kinematics (capture/inverse_kinematics.h)
// runs on.
//
// The seven steps (pelvis frame, hip centres by HipCentreMethod, knee and ankle centres, segment
// frames of the static pose, the subject model and its hierarchical fit, markers, the report):
// docs/METHODS.md#capture-subject-scaling-capturescalingh.
#pragma once

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "capture/functional_joint.h"
#include "capture/inverse_kinematics.h"
#include "capture/marker_recording.h"
#include "capture/marker_set.h"
#include "core/joints.h"
#include "model/leg_model.h"
#include "model/model_generator.h"

namespace legtrack {

enum class HipCentreMethod { kHarrington2007, kVirtualMarkers, kFunctional };
// "harrington2007", "virtual_markers", "functional".
std::string HipCentreMethodToString(HipCentreMethod method);
// InputError naming `where` (the option) and the text, listing the accepted names.
HipCentreMethod StringToHipCentreMethod(const std::string& text, const std::string& where = "hip_centre");

struct ScalingOptions {
  // How the hip joint centres are found (docs/METHODS.md). Default: the Harrington et al. 2007
  // regression, which every set with ASIS and PSIS/sacrum markers supports.
  HipCentreMethod hip_centre = HipCentreMethod::kHarrington2007;
  // SCoRE settings for HipCentreMethod::kFunctional.
  FunctionalJointOptions functional;
  // Use the set's virtual knee/ankle centre points when medial markers are missing. Default true
  // (they are the lab's own construction, better than default widths).
  bool use_virtual_joint_centres = true;
  // Static frames used: times in [start_time, end_time] (s; end_time <= start_time = to the end).
  double start_time = 0.0;
  double end_time = 0.0;
  // Knee width (femoral epicondyles) and ankle width (malleoli), m, for sets without medial markers
  // (> 0). Defaults 0.10 m and 0.07 m: typical adult values (our choice; Plug-in Gait asks the
  // operator to measure them). Marker radius (>= 0), m: 0.007 (14 mm markers).
  double knee_width = 0.10;
  double ankle_width = 0.07;
  // Take each side's knee and ankle width from the static trial when it carries them
  // (MarkerRecording::subject_measurements: Plug-in Gait's measured widths in a C3D) instead of
  // knee_width / ankle_width. Default true: the operator measured them on this subject. On the Vicon
  // ScalingSummary::knee_centre_method / ankle_centre_method say which widths were used.
  bool widths_from_static_trial = true;
  double marker_radius = 0.007;
  // Ankle axis along the line through the malleoli (lateral to medial, in the shank frame of the static
  // pose) when the static trial has both, instead of the generated model's Inman/gait2354 axis: the
  // empirical ankle axis passes just distal to the tips of both malleoli (Inman, "The Joints of the
  // Ankle", 1976), and it follows the subject's tibial torsion, which a fixed axis in a frame built on
  // the knee axis cannot. Default true (on the AddBiomechanics walking trials the fixed axis gives
  // 2.5-4.4 deg ankle RMSE against AddBiomechanics' IK, the malleolar axis 1.9-4.0 deg). A functional
  // ankle axis was tried and is not offered: the hinge axis between the shank and foot markers of
  // those walking trials (EstimateFunctionalHingeAxis, 18-28 deg of range) leaves 4-5 deg of residual
  // (the foot also turns about the subtalar axis) and its direction scatters over 44 deg between
  // trials of one subject.
  bool ankle_axis_from_malleoli = true;
  // Knee axis from the motion trial passed to ScaleSubject (the functional hinge axis between the
  // thigh's and the shank's IK markers, capture/functional_joint.h EstimateFunctionalHingeAxis, mapped
  // into the static trial by the thigh markers) instead of the epicondyle line, the knee centre kept.
  // Default false: it needs a motion trial with 3 IK markers on each thigh and shank (Plug-in Gait has
  // 2 on the thigh) and at least `knee_axis_min_range` of knee motion. On the gait2354 subject01 walk
  // the functional axis is 11.2 (right) and 7.6 (left) deg off the epicondyle line, and the largest
  // marker error of that walk falls from 40.1 to 38.0 mm with it; on the AddBiomechanics walking
  // trials it is 7-15 deg off and brings every right ankle 0.2-0.3 deg closer to AddBiomechanics'
  // IK (tests/capture/convert_test.cc), but over the drop jumps their hip flexion moves 0.2-0.4 deg
  // away from it, hence not the default.
  bool knee_axis_from_motion = false;
  // Smallest knee rotation range (radians) in the motion trial for the functional knee axis: 30 deg.
  double knee_axis_min_range = 30.0 * M_PI / 180.0;
  // Joint limits of the subject model: the generated model's (AAOS active ranges, core/joints.h)
  // widened on both sides by this much, radians (>= 0). Default 20 deg. Why: marker IK on real data
  // leaves the active range by the static-pose offset (the zero of the angles is the static pose,
  // here 5-12 deg of ankle dorsiflexion away from OpenSim's zero) plus soft-tissue motion; with the
  // AAOS 20 deg dorsiflexion limit the ankle of the AddBiomechanics walking trials sat on its bound
  // for a third of the stance (with margin 0 the right ankle RMSE of walkingTO1 grows from 4.0 to
  // 4.6 deg). The limits stay a guard against nonsense, not a model of the joint.
  double joint_limit_margin = 20.0 * M_PI / 180.0;
  // Body mass, kg, for the generated model's girths (surface only; the kinematics do not use it).
  double body_mass = 70.0;
  // Mesh resolution of the subject model (model/model_generator.h).
  MeshGeneratorOptions mesh;
  // IK used for the static pose report (filtering off by default: the frames are averaged anyway).
  InverseKinematicsOptions static_ik = [] {
    InverseKinematicsOptions o;
    o.filter.cutoff_hz = 0.0;
    return o;
  }();
  // Throws InputError naming the field when a value is out of range.
  void Validate() const;
};

// ScalingOptions as declared fields (core/option_fields.h), the SCoRE settings flat
// (functional_min_frames, functional_min_conditioning); the mesh resolution is not among them (it
// changes the subject's surface only).
class OptionVisitor;
void VisitFields(ScalingOptions& options, OptionVisitor& visit);

struct ScalingSummary {
  std::string static_trial;
  std::string marker_set;
  int num_static_frames = 0;
  std::string hip_centre_method;    // what was used, e.g. "harrington2007"
  std::string knee_centre_method;   // "epicondyle midpoint", "virtual markers", "lateral marker + width"
  std::string ankle_centre_method;
  std::string hip_centre_detail;    // e.g. the SCoRE fit of the functional method ("" otherwise)
  std::string knee_axis_detail;     // the functional knee axis fits ("" without knee_axis_from_motion)
  Eigen::Vector3d hip_centre_r = Eigen::Vector3d::Zero(), hip_centre_l = Eigen::Vector3d::Zero();  // world, static trial, m
  double hip_width = 0.0;           // m, between the hip centres
  double thigh_length_r = 0.0, thigh_length_l = 0.0, shank_length_r = 0.0, shank_length_l = 0.0;  // m
  // RMS distance (m) of the fitted static pose's frame points and joint centres from the measured ones
  // (how well the model's joints can take the measured anatomical frames; hinge knee, oblique ankle).
  double landmark_rms_error = 0.0;
  // IK on every static frame with the final model: mean over frames of the per-frame RMS, and the
  // largest single marker error (m) with its marker.
  double static_rms_error = 0.0;
  double static_max_error = 0.0;
  std::string static_max_error_marker;
  JointAngles static_angles = JointAngles::Zero();  // radians, the static pose's joint angles
  std::vector<std::string> warnings;                // markers not placed etc.
  // OpenSim's guideline: static RMS < 1 cm and max < 2 cm.
  bool MeetsGuideline() const { return static_rms_error < 0.01 && static_max_error < 0.02; }
  std::string BriefReport() const;
};

struct SubjectScaling {
  LegModel model;
  LegPose static_pose;
  ScalingSummary summary;
};

// Scales a subject from a static trial of `set`. InputError naming the trial and the marker for a
// missing landmark (ASIS, PSIS/sacrum; hip centres with kVirtualMarkers; knee/ankle lateral markers,
// heel and toe) or a static window without frames.
// `functional_trial`: the motion trial for HipCentreMethod::kFunctional and knee_axis_from_motion
// (InputError when it is missing for either; unused otherwise).
SubjectScaling ScaleSubject(const MarkerRecording& static_trial, const MarkerSet& set,
                            const ScalingOptions& options = {}, const MarkerRecording* functional_trial = nullptr);

}  // namespace legtrack
