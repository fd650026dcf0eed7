// One conversion run as a single call: the run's files, its subject model and the choices that set
// several options at once, over ConvertOptions (capture/convert.h), checked, read and converted.
// The command-line program is this call over the declared fields (core/option_cli.h); a pipeline
// reads the same fields from YAML (core/option_yaml.h).
#pragma once

#include <filesystem>
#include <vector>

#include "capture/convert.h"
#include "capture/osim_model.h"

namespace legtrack {

struct ConvertRequest {
  // Trials (.trc, .c3d), one or more; each trial's file stem names its outputs.
  std::vector<std::filesystem::path> trials;
  // Static trials for scaling: none (each trial is scaled from its own first frame that shows every
  // landmark), one for all trials, or one per trial in the trials' order.
  std::vector<std::filesystem::path> static_trials;
  // Reference angles (ConvertTrial::reference): none, or one per trial in the trials' order.
  std::vector<std::filesystem::path> references;
  // Subject model with markers used instead of scaling: a legtrack model .yaml, or an OpenSim .osim
  // (IK then runs on its exact OpenSim kinematics). Empty (default): scaled from the static trials.
  std::filesystem::path model;
  // How an .osim model's functions are evaluated (default OpenSim's); another reading needs an .osim.
  OsimFunctionReading osim_reading = OsimFunctionReading::kOpenSim;
  // AddBiomechanics' IK: options.ik.joint_targets on (with its estimator as set), and the markers it
  // leaves out of the fit: with an .osim the ones the file does not call anatomical (<fixed>false),
  // without a model the marker set's tracking markers (ConvertOptions::exclude_tracking_markers). With
  // an .osim the lumbar joint is then free by default (ChooseAddBioLumbar). Another model than an
  // .osim is an InputError. Default false.
  bool addbio_ik = false;
  // The lumbar joint of an .osim: free (whole-body IK of the trunk; needs an .osim), or, with
  // addbio_ik, locked (legs-only IK). Not both. Default: neither (locked without addbio_ik).
  bool free_lumbar = false;
  bool lock_lumbar = false;
  // Draw the per-trial pictures with options.draw_charts (default true).
  bool pictures = true;
  // The options; options.out_dir is required. lumbar and added_set_markers are set from the model.
  ConvertOptions options;
};

// The request's choices as declared fields (core/option_fields.h): out_dir (of the options), model,
// osim_reading, addbio_ik, free_lumbar, lock_lumbar, pictures, and `options` (VisitFields of
// ConvertOptions). The file lists are named by the caller.
class OptionVisitor;
void VisitFields(ConvertRequest& request, OptionVisitor& visit);

// Checks the request (the output folder given, one or more trials, the counts of static trials and
// references, the model each choice needs), the options (ConvertOptions::Validate) and the output
// folder (CheckOutputFolder) before anything is read; reads every file once (ReadConvertTrials) and
// the model (an .osim with its exact chain and the lumbar joint as chosen, what was read logged);
// then RunConvert. InputError, nothing written, for any of these and for what RunConvert refuses.
ConvertSummary RunConvertRequest(const ConvertRequest& request);

}  // namespace legtrack
