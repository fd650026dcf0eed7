// legtrack-convert: marker recordings (TRC, C3D) -> joint angles (.mot), per-frame marker errors, their
// pictures, a comparison with reference angles, the training set and the Parzen prior. Thin: the work
// is in capture/convert.h; the pictures are drawn by render/chart.h (render_io).
#include <CLI/CLI.hpp>

#include <iostream>
#include <optional>

#include "capture/convert.h"
#include "capture/osim_model.h"
#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/log.h"
#include "core/output_transaction.h"
#include "model/model_io.h"
#include "render/chart.h"
#include "core/text.h"

namespace {

int Run(int argc, char** argv) {
  CLI::App app{"legtrack-convert: marker recordings -> joint angles, training set and prior (Brox et al., Sec. 3)"};
  app.set_version_flag("--version", legtrack::VersionString());
  legtrack::ConvertOptions options;
  std::string out, marker_set, model_file, hip = "harrington2007";
  std::vector<std::string> statics, trials, references;
  bool quiet = false, list_sets = false, no_prior = false, no_pictures = false;
  app.footer(
      "Writes into --out, per trial: <trial>.mot (joint angles in degrees for OpenSim, knee flexion positive as in "
      "Rajagopal-family models), <trial>_markers.csv (per-frame marker errors, metres), <trial>_angles.png and "
      "<trial>_marker_errors.png, with --reference <trial>_vs_reference.csv (radians); the scaled subject "
      "<static or trial>_model.yaml / .ply (none with --model); for all trials training.csv (joint angles, radians, "
      "at --rate), prior.yaml and convert.yaml (the options as resolved). Example: legtrack-convert --out out/s1 "
      "--static s1_static.trc s1_walk1.trc s1_walk2.trc");
  app.add_option("trials", trials, "Trials (.trc, .c3d), one or more");
  app.add_option("--out", out, "Output folder (required; created if missing)");
  app.add_option("--marker-set", marker_set,
                 "Shipped marker set name (--list-marker-sets prints them) or YAML file (default: found from the "
                 "trial's marker names)");
  app.add_option("--static", statics,
                 "Static trial for scaling: once for all trials, or once per trial in order (default: each trial "
                 "scales from its own first frame showing every landmark; a static trial fits better)")
      ->allow_extra_args(false);
  app.add_option("--model", model_file,
                 "Subject model with markers to use instead of scaling: a legtrack model .yaml, or an OpenSim "
                 ".osim (its joint frames, axes and markers; IK then runs on its exact OpenSim kinematics, "
                 "see capture/osim_model.h)");
  app.add_option("--ik-setup", options.ik_setup,
                 "OpenSim IK setup (.xml) whose marker task weights replace the marker set's (to compare with "
                 "the IK it ran)");
  std::string osim_reading = "opensim";
  app.add_option("--osim-reading", osim_reading,
                 "How an .osim model's functions are evaluated: opensim, or nimble (PolynomialFunction "
                 "coefficients lowest power first, as AddBiomechanics' engine reads them; to compare with "
                 "AddBiomechanics' IK, see capture/osim_model.h)")
      ->check(CLI::IsMember({"opensim", "nimble"}))
      ->capture_default_str();
  bool addbio_ik = false;
  CLI::Option* addbio_flag =
      app.add_flag("--addbio-ik", addbio_ik,
                   "AddBiomechanics' IK: fit only the anatomical markers, plus joint centre and axis terms from "
                   "each trial (capture/inverse_kinematics.h FunctionalJointTargetOptions). With --model "
                   "FILE.osim the anatomical markers are those the file calls so (<fixed>true</fixed>) and the "
                   "trunk is fitted through a free lumbar joint as --free-lumbar does, when the model has one and "
                   "every trial records at least 2 of its torso markers (else the lumbar stays locked; the "
                   "terminal and convert.yaml say which and why). Without --model (our own scaling) the marker "
                   "set's `tracking: true` markers are left out of the fit (capture/marker_set.h)");
  std::string joint_targets = "sphere_cylinder";
  app.add_option("--joint-targets", joint_targets,
                 "With --addbio-ik, where the joint terms come from: functional (SCoRE hip centres, hinge knee "
                 "axes, fixed weights) or sphere_cylinder (AddBiomechanics' sphere and cylinder fits from a "
                 "first IK, weights from their losses; capture/joint_fit.h)")
      ->check(CLI::IsMember({"functional", "sphere_cylinder"}))
      ->capture_default_str();
  bool free_lumbar = false, lock_lumbar = false;
  CLI::Option* free_flag =
      app.add_flag("--free-lumbar", free_lumbar,
                   "Whole-body IK of the trunk (with --model FILE.osim; --addbio-ik does it by default): the "
                   "torso's markers fitted through free lumbar_extension / bending / rotation coordinates, written "
                   "to the .mot beside our angles; the training set and the tracker's model are unchanged "
                   "(capture/osim_model.h WithFreeLumbar)");
  app.add_flag("--lock-lumbar", lock_lumbar,
               "With --addbio-ik: keep the lumbar joint locked (the torso welded to the pelvis at lumbar 0, its "
               "markers not fitted), legs-only IK")
      ->needs(addbio_flag)
      ->excludes(free_flag);
  app.add_option("--cutoff", options.ik.filter.cutoff_hz, "Marker low-pass cut-off (zero-lag), Hz (0 = off; 10-15 for running and jumps)")->capture_default_str();
  app.add_option("--rate", options.training.sample_rate, "Sample rate of training.csv and the prior: every trial is resampled to it, Hz")->capture_default_str();
  app.add_option("--hip-centre", hip, "Hip joint centre: harrington2007 (regression on the pelvis markers), virtual_markers (the lab's "
                 "hip-centre markers in the static trial, e.g. R_HJC / L_HJC) or functional (SCoRE over the trial)")->capture_default_str();
  app.add_flag("--functional-knee-axis", options.scaling.knee_axis_from_motion,
               "Knee axis from each trial's thigh and shank markers (functional hinge axis) instead of the "
               "epicondyle line (needs 3 IK markers on each thigh and shank)");
  app.add_option("--knee-width", options.scaling.knee_width,
                 "Knee width for sets without medial markers, m, where the static trial does not carry the "
                 "subject's (a C3D's PROCESSING:RKneeWidth / LKneeWidth)")
      ->capture_default_str();
  app.add_option("--ankle-width", options.scaling.ankle_width,
                 "Ankle width for sets without medial markers, m, where the static trial does not carry the "
                 "subject's (PROCESSING:RAnkleWidth / LAnkleWidth)")
      ->capture_default_str();
  bool default_widths = false;
  app.add_flag("--ignore-measured-widths", default_widths,
               "Use --knee-width / --ankle-width even where the static trial carries measured widths");
  app.add_option("--lock", options.ik.locked_joints, "Joints held at 0 in IK, comma-separated, e.g. subtalar_angle_r,subtalar_angle_l (names: "
                 "hip_flexion, hip_adduction, hip_rotation, knee_angle, ankle_angle, subtalar_angle with _r / _l)")
      ->delimiter(',');
  app.add_option("--reference", references,
                 "Reference angles (OpenSim .mot/.sto, degrees or radians as its inDegrees says) of a trial: once "
                 "per trial, in the trials' order. Drawn dashed on the angle picture and compared per joint "
                 "(terminal table, <trial>_vs_reference.csv)")
      ->allow_extra_args(false);
  app.add_option("--reference-model", options.reference_model,
                 "Knee sign of the references: auto (legtrack's own .mot by its header, otherwise negative in "
                 "flexion when the median knee angle is below -5 deg), or the model: gait2354, gait2392, hamner (negative), rajagopal, lai_uhlrich, "
                 "addbiomechanics, legtrack (positive)")
      ->capture_default_str();
  app.add_flag("--no-pictures", no_pictures, "Write no <trial>_angles.png / <trial>_marker_errors.png");
  app.add_flag("--no-prior", no_prior, "Write angles and marker errors only (no training.csv / prior.yaml)");
  app.add_flag("--list-marker-sets", list_sets, "Print the shipped marker sets and exit");
  app.add_flag("--quiet", quiet, "Print warnings and errors only");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : legtrack::kExitInputError;
  }
  legtrack::SetLogQuiet(quiet);
  options.scaling.widths_from_static_trial = !default_widths;
  if (list_sets) {
    for (const legtrack::MarkerSet& s : legtrack::BuiltinMarkerSets()) std::cout << s.name << ": " << s.description << "\n";
    return 0;
  }
  if (out.empty()) {
    legtrack::ThrowInputError("--out", "an output folder is required",
                              "Give --out DIR, e.g. --out out/subject1 (the angles, marker errors, pictures and prior go "
                              "there; see --help)");
  }
  if (trials.empty()) legtrack::ThrowInputError("command line", "no trial given", "Name one or more .trc/.c3d files");
  if (!statics.empty() && statics.size() != 1 && statics.size() != trials.size()) {
    legtrack::ThrowInputError("--static", "given " + legtrack::CountOf(statics.size(), "time") + " for " +
                                              legtrack::CountOf(trials.size(), "trial"),
                              "Give it once (for all trials) or once per trial, in the trials' order");
  }
  if (!references.empty() && references.size() != trials.size()) {
    legtrack::ThrowInputError("--reference", "given " + legtrack::CountOf(references.size(), "time") + " for " +
                                                 legtrack::CountOf(trials.size(), "trial"),
                              "Give it once per trial, in the trials' order (convert trials without a reference in "
                              "a separate run)");
  }
  if (free_lumbar && std::filesystem::path(model_file).extension() != ".osim") {
    legtrack::ThrowInputError("--free-lumbar", "needs an .osim model (its torso and lumbar joint)", "Give --model FILE.osim");
  }
  if (addbio_ik && !model_file.empty() && std::filesystem::path(model_file).extension() != ".osim") {
    legtrack::ThrowInputError("--addbio-ik", "needs an .osim model (its anatomical / tracking markers) or none",
                              "Give --model FILE.osim, or leave --model out to scale from the static trial (the "
                              "marker set's tracking markers are then left out of the fit)");
  }
  if (addbio_ik) {
    options.ik.joint_targets.enabled = true;
    options.ik.joint_targets.estimator = legtrack::StringToJointTargetEstimator(joint_targets, "--joint-targets");
    // The markers left out of the fit: with an .osim its <fixed>false</fixed> ones (below), without a
    // model the marker set's tracking ones.
    options.exclude_tracking_markers = model_file.empty();
  }
  const legtrack::OsimFunctionReading reading = legtrack::StringToOsimFunctionReading(osim_reading, "--osim-reading");
  if (reading != legtrack::OsimFunctionReading::kOpenSim && std::filesystem::path(model_file).extension() != ".osim") {
    legtrack::ThrowInputError("--osim-reading", "applies to an .osim model only", "Give --model FILE.osim");
  }
  options.out_dir = out;
  options.marker_set = marker_set;
  options.scaling.hip_centre = legtrack::StringToHipCentreMethod(hip);
  options.write_prior = !no_prior;
  if (!no_pictures) {
    options.chart_png = [](const legtrack::LineChart& chart) { return legtrack::LineChartPng(chart); };
  }
  std::vector<legtrack::ConvertTrial> inputs;
  for (size_t i = 0; i < trials.size(); ++i) {
    legtrack::ConvertTrial t;
    t.trial = trials[i];
    if (!statics.empty()) t.static_trial = statics.size() == 1 ? statics[0] : statics[i];
    if (!references.empty()) t.reference = references[i];
    inputs.push_back(t);
  }
  // Every file is read once: the trials here (ChooseAddBioLumbar looks at them before RunConvert
  // converts them), the .osim's text below (built with the lumbar locked, then with it free).
  options.Validate();  // bad options before any file is read, as RunConvert does
  legtrack::CheckOutputFolder(options.out_dir, "--out");  // a file there or a read-only place: before any work
  const std::vector<legtrack::ConvertTrialInput> read_inputs = legtrack::ReadConvertTrials(inputs, options.read);
  std::optional<legtrack::LegModel> model;
  std::optional<legtrack::OsimChainKinematics> chain;  // an .osim: IK on its exact OpenSim kinematics
  if (!model_file.empty()) {
    const std::filesystem::path path(model_file);
    if (path.extension() == ".osim") {
      legtrack::OsimReadSummary osim_summary;
      legtrack::OsimReadOptions osim_options;
      osim_options.function_reading = reading;
      // The lumbar joint: --free-lumbar, --lock-lumbar, or --addbio-ik's default (ChooseAddBioLumbar,
      // from the model built with the lumbar locked, built again with it free).
      legtrack::LumbarChoice lumbar;
      lumbar.free = free_lumbar;
      lumbar.reason = free_lumbar ? "--free-lumbar"
                      : addbio_ik ? "--lock-lumbar (the torso welded to the pelvis at lumbar 0)"
                                  : "no --addbio-ik or --free-lumbar";
      const std::string osim_text = legtrack::ReadFileToString(path);
      std::optional<legtrack::OsimLegModelAndChain> read;
      read.emplace(legtrack::ReadOsimLegModelAndChain(
          path, osim_text, free_lumbar ? legtrack::WithFreeLumbar(osim_options) : osim_options, &osim_summary));
      if (addbio_ik && !free_lumbar && !lock_lumbar) {
        lumbar = legtrack::ChooseAddBioLumbar(osim_summary, read_inputs);
        if (lumbar.free) {
          read.emplace(
              legtrack::ReadOsimLegModelAndChain(path, osim_text, legtrack::WithFreeLumbar(osim_options), &osim_summary));
        }
      }
      model = std::move(read->model);
      chain = std::move(read->chain);
      legtrack::LogInfo(osim_summary.BriefReport());
      legtrack::LogInfo("IK on the " + chain->Describe());
      if (addbio_ik || free_lumbar) legtrack::LogInfo(lumbar.BriefReport());
      options.lumbar = lumbar;
      if (lumbar.free) options.added_set_markers = osim_summary.markers_on_extra_bodies;
      if (addbio_ik) options.ik.excluded_markers = osim_summary.markers_not_fixed;
    } else {
      model = legtrack::ReadLegModel(path);
    }
  }
  const legtrack::ConvertSummary summary =
      legtrack::RunConvert(read_inputs, options, model ? &*model : nullptr, chain ? &*chain : nullptr);
  std::cout << summary.Table() << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return legtrack::RunMain([&] { return Run(argc, argv); }); }
