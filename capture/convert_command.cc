#include "capture/convert_command.h"

#include <optional>
#include <string>
#include <utility>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/log.h"
#include "core/option_fields.h"
#include "core/output_transaction.h"
#include "core/text.h"
#include "model/model_io.h"

namespace legtrack {

void VisitFields(ConvertRequest& r, OptionVisitor& v) {
  v.Field({"out_dir", "Output folder (required; created if missing)", "--out"}, &r.options.out_dir);
  v.Field({"model",
           "Subject model with markers to use instead of scaling: a legtrack model .yaml, or an OpenSim .osim (its "
           "joint frames, axes and markers; IK then runs on its exact OpenSim kinematics, see capture/osim_model.h)"},
          &r.model);
  VisitChoice(v,
              {"osim_reading",
               "How an .osim model's functions are evaluated: opensim, or nimble (PolynomialFunction coefficients "
               "lowest power first, as AddBiomechanics' engine reads them; to compare with AddBiomechanics' IK, see "
               "capture/osim_model.h)"},
              &r.osim_reading, OsimFunctionReadingToString, StringToOsimFunctionReading,
              {"opensim", "nimble"});
  v.Field({"addbio_ik",
           "AddBiomechanics' IK: fit only the anatomical markers, plus joint centre and axis terms from each trial "
           "(capture/inverse_kinematics.h FunctionalJointTargetOptions). With --model FILE.osim the anatomical "
           "markers are those the file calls so (<fixed>true</fixed>) and the trunk is fitted through a free lumbar "
           "joint as --free-lumbar does, when the model has one and every trial records at least 2 of its torso "
           "markers (else the lumbar stays locked; the terminal and convert.yaml say which and why). Without "
           "--model (our own scaling) the marker set's `tracking: true` markers are left out of the fit "
           "(capture/marker_set.h)"},
          &r.addbio_ik);
  v.Field({"free_lumbar",
           "Whole-body IK of the trunk (with --model FILE.osim; --addbio-ik does it by default): the torso's markers "
           "fitted through free lumbar_extension / bending / rotation coordinates, written to the .mot beside our "
           "angles; the training set and the tracker's model are unchanged (capture/osim_model.h WithFreeLumbar)"},
          &r.free_lumbar);
  v.Field({"lock_lumbar",
           "With --addbio-ik: keep the lumbar joint locked (the torso welded to the pelvis at lumbar 0, its markers "
           "not fitted), legs-only IK"},
          &r.lock_lumbar);
  v.Field({"pictures", "Write no <trial>_angles.png / <trial>_marker_errors.png", "!--no-pictures"}, &r.pictures);
  v.Section({"options", "The conversion's options", "--"}, [&] { VisitFields(r.options, v); });
}

namespace {

bool IsOsim(const std::filesystem::path& path) { return path.extension() == ".osim"; }

// The lumbar choices against each other (the command's rules for its flags).
void CheckLumbarChoice(const ConvertRequest& r) {
  if (r.lock_lumbar && !r.addbio_ik) {
    ThrowInputError("command line", "--lock-lumbar requires --addbio-ik (it keeps the lumbar joint of its IK locked)",
                    "Add --addbio-ik, or leave --lock-lumbar out");
  }
  if (r.lock_lumbar && r.free_lumbar) {
    ThrowInputError("command line", "--lock-lumbar excludes --free-lumbar", "Give one of them");
  }
}

// The request's files and the model each choice needs, before anything is read.
void CheckRequest(const ConvertRequest& r) {
  CheckLumbarChoice(r);
  if (r.options.out_dir.empty()) {
    ThrowInputError("--out", "an output folder is required",
                    "Give --out DIR, e.g. --out out/subject1 (the angles, marker errors, pictures and prior go "
                    "there; see --help)");
  }
  if (r.trials.empty()) ThrowInputError("command line", "no trial given", "Name one or more .trc/.c3d files");
  const size_t num_trials = r.trials.size(), num_statics = r.static_trials.size();
  if (num_statics != 0 && num_statics != 1 && num_statics != num_trials) {
    ThrowInputError("--static", "given " + CountOf(num_statics, "time") + " for " + CountOf(num_trials, "trial"),
                    "Give it once (for all trials) or once per trial, in the trials' order");
  }
  if (!r.references.empty() && r.references.size() != num_trials) {
    ThrowInputError("--reference",
                    "given " + CountOf(r.references.size(), "time") + " for " + CountOf(num_trials, "trial"),
                    "Give it once per trial, in the trials' order (convert trials without a reference in a separate "
                    "run)");
  }
  if (r.free_lumbar && !IsOsim(r.model)) {
    ThrowInputError("--free-lumbar", "needs an .osim model (its torso and lumbar joint)", "Give --model FILE.osim");
  }
  if (r.addbio_ik && !r.model.empty() && !IsOsim(r.model)) {
    ThrowInputError("--addbio-ik", "needs an .osim model (its anatomical / tracking markers) or none",
                    "Give --model FILE.osim, or leave --model out to scale from the static trial (the marker set's "
                    "tracking markers are then left out of the fit)");
  }
  if (r.osim_reading != OsimFunctionReading::kOpenSim && !IsOsim(r.model)) {
    ThrowInputError("--osim-reading", "applies to an .osim model only", "Give --model FILE.osim");
  }
}

// The options as the request's choices set them (those the model sets come with it, ReadGivenModel).
ConvertOptions ResolvedOptions(const ConvertRequest& r) {
  ConvertOptions options = r.options;
  if (r.addbio_ik) {
    options.ik.joint_targets.enabled = true;
    // The markers left out of the fit: with an .osim its <fixed>false</fixed> ones (ReadOsimModel),
    // without a model the marker set's tracking ones.
    options.exclude_tracking_markers = r.model.empty();
  }
  if (!r.pictures) options.draw_charts = nullptr;
  return options;
}

std::vector<ConvertTrial> TrialsOf(const ConvertRequest& r) {
  std::vector<ConvertTrial> trials;
  for (size_t i = 0; i < r.trials.size(); ++i) {
    ConvertTrial t;
    t.trial = r.trials[i];
    if (!r.static_trials.empty()) t.static_trial = r.static_trials.size() == 1 ? r.static_trials[0] : r.static_trials[i];
    if (!r.references.empty()) t.reference = r.references[i];
    trials.push_back(t);
  }
  return trials;
}

struct GivenModel {
  std::optional<LegModel> model;
  std::optional<OsimChainKinematics> chain;  // an .osim: IK on its exact OpenSim kinematics
};

// An .osim model and its exact chain, with the lumbar joint as the request chooses: free_lumbar,
// lock_lumbar, or addbio_ik's default (ChooseAddBioLumbar on the trials read, from the model built
// with the lumbar locked, then built again with it free). The file is read once. Logs what was read
// and records the choice, the markers it adds and the markers it leaves out in `options`.
GivenModel ReadOsimModel(const ConvertRequest& r, const std::vector<ConvertTrialInput>& inputs,
                         ConvertOptions* options) {
  OsimReadSummary summary;
  OsimReadOptions osim_options;
  osim_options.function_reading = r.osim_reading;
  LumbarChoice lumbar;
  lumbar.free = r.free_lumbar;
  lumbar.reason = r.free_lumbar ? "--free-lumbar"
                  : r.addbio_ik ? "--lock-lumbar (the torso welded to the pelvis at lumbar 0)"
                                : "no --addbio-ik or --free-lumbar";
  const std::string osim_text = ReadFileToString(r.model);
  std::optional<OsimLegModelAndChain> read;
  read.emplace(ReadOsimLegModelAndChain(r.model, osim_text, r.free_lumbar ? WithFreeLumbar(osim_options) : osim_options,
                                        &summary));
  if (r.addbio_ik && !r.free_lumbar && !r.lock_lumbar) {
    lumbar = ChooseAddBioLumbar(summary, inputs);
    if (lumbar.free) read.emplace(ReadOsimLegModelAndChain(r.model, osim_text, WithFreeLumbar(osim_options), &summary));
  }
  GivenModel given;
  given.model = std::move(read->model);
  given.chain = std::move(read->chain);
  LogInfo(summary.BriefReport());
  LogInfo("IK on the " + given.chain->Describe());
  if (r.addbio_ik || r.free_lumbar) LogInfo(lumbar.BriefReport());
  options->lumbar = lumbar;
  if (lumbar.free) options->added_set_markers = summary.markers_on_extra_bodies;
  if (r.addbio_ik) options->ik.excluded_markers = summary.markers_not_fixed;
  return given;
}

GivenModel ReadGivenModel(const ConvertRequest& r, const std::vector<ConvertTrialInput>& inputs,
                          ConvertOptions* options) {
  if (r.model.empty()) return {};
  if (IsOsim(r.model)) return ReadOsimModel(r, inputs, options);
  GivenModel given;
  given.model = ReadLegModel(r.model);
  return given;
}

}  // namespace

ConvertSummary RunConvertRequest(const ConvertRequest& request) {
  CheckRequest(request);
  ConvertOptions options = ResolvedOptions(request);
  // Bad options and an unusable output folder (a file there, a read-only place) before any file is read.
  options.Validate();
  CheckOutputFolder(options.out_dir, "--out");
  // Every file is read once: the trials here (ChooseAddBioLumbar looks at them before RunConvert
  // converts them), the model's text in ReadGivenModel.
  const std::vector<ConvertTrialInput> inputs = ReadConvertTrials(TrialsOf(request), options.read);
  const GivenModel given = ReadGivenModel(request, inputs, &options);
  return RunConvert(inputs, options, given.model ? &*given.model : nullptr, given.chain ? &*given.chain : nullptr);
}

}  // namespace legtrack
