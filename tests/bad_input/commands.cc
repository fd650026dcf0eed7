// The valid commands the generated tables start from, the generated tables, and the case runner.
#include <algorithm>
#include <cctype>
#include <map>

#include <gtest/gtest.h>

#include "core/data_dir.h"
#include "tests/bad_input/cases.h"
#include "tests/test_util.h"

namespace legtrack::bad_input {

Step CopyShared(std::string rel, std::string shared, Edit edit) {
  return [rel, shared, edit](const fs::path& d) {
    test::ExpectLabel({"real_data", "heavy"}, "reads the shared data");
    const auto root = SharedDataDir();
    if (!root || !fs::exists(*root / shared)) throw SkipCase{"shared data not found: " + shared};
    std::string bytes = test::ReadBytes(*root / shared);
    if (edit) bytes = edit(bytes);
    fs::create_directories((d / rel).parent_path());
    test::WriteBytes(d / rel, bytes);
  };
}

void RunCase(const Case& c) {
  if (Fixtures().empty()) GTEST_FAIL() << "no fixtures";
  const fs::path d = test::TempDir("work");
  const fs::path log = test::TempDir("log");
  const fs::path o = Expand(c.o, d, d);
  try {
    for (const Step& step : c.setup) step(d);
  } catch (const SkipCase& skip) {
    GTEST_SKIP() << skip.why;
  }
  const Listing before = Snapshot(d);
  const Outcome outcome = Execute(c.tool, Arguments(c.args, d, o), log / "stderr.txt", c.timeout);
  std::vector<std::string> expected;
  for (const auto& e : c.expect) expected.push_back(Expand(e, d, o));
  std::vector<std::string> problems = OutcomeProblems(outcome, c.exit, expected, c.forbid);
  if (c.exit != 0) {
    for (const auto& change : Changes(before, Snapshot(d), c.allow)) problems.push_back("left behind: " + change);
  }
  Report(problems, outcome);
}

// ---- the commands ---------------------------------------------------------------------------------

namespace {

std::vector<Step> ModelIn() { return {Copy("in/model.yaml", "model/model.yaml"), Copy("in/model.ply", "model/model.ply")}; }
std::vector<Step> PriorIn() {
  return {Copy("in/prior.yaml", "prior/prior.yaml"), Copy("in/prior.samples.csv", "prior/prior.samples.csv")};
}
std::vector<Step> Join(std::vector<Step> a, const std::vector<Step>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

std::vector<Command> MakeCommands() {
  const Input model_yaml{"in/model.yaml", "yaml", "model"};
  const Input model_ply{"in/model.ply", "ply"};
  const Input prior_yaml{"in/prior.yaml", "yaml", "prior"};
  const Input prior_samples{"in/prior.samples.csv", "csv"};
  const Input target{"in/target.yaml", "yaml", "target"};
  const Input image{"in/images/cam2/view_004.png", "png"};
  const Input detections{"in/det/detections.yaml", "yaml", "detections"};
  std::vector<Command> c;
  c.push_back({"model_generic", "legtrack-model", "--quiet generic --out {o}/model.yaml", {}, {}, false, "model.yaml",
               "model.ply"});
  c.push_back({"model_measured", "legtrack-model", "--quiet measured --height 1.7 --mass 65 --out {o}/model.yaml", {}, {},
               false, "model.yaml", "model.ply"});
  c.push_back({"model_pose_csv", "legtrack-model",
               "--quiet pose --model {d}/in/model.yaml --pose-csv {d}/in/angles.csv --every 20 --picture-poses 2 --out {o}",
               Join(ModelIn(), {Copy("in/angles.csv", "pose/angles.csv")}),
               {model_yaml, model_ply, {"in/angles.csv", "csv"}}, true});
  c.push_back({"model_pose_motion", "legtrack-model",
               "--quiet pose --model {d}/in/model.yaml --motion walking --cycles 1 --every 20 --picture-poses 2 --out {o}",
               ModelIn(), {model_yaml, model_ply}, true});
  c.push_back({"prior_build", "legtrack-prior", "--quiet build --out {o}/prior.yaml {d}/in/a.csv {d}/in/b.mot",
               {Copy("in/a.csv", "pose/angles.csv"), Copy("in/b.mot", "session/truth/angles.mot")},
               {{"in/a.csv", "csv"}, {"in/b.mot", "mot"}}, false, "prior.yaml", "prior.samples.csv"});
  c.push_back({"prior_info", "legtrack-prior", "--quiet info {d}/in/prior.yaml", PriorIn(), {prior_yaml, prior_samples},
               false, "", ""});
  c.push_back({"prior_eval", "legtrack-prior", "--quiet eval {d}/in/prior.yaml {d}/in/q.csv --out {o}/eval.csv",
               Join(PriorIn(), {Copy("in/q.csv", "pose/angles.csv")}),
               {prior_yaml, prior_samples, {"in/q.csv", "csv"}}, false, "eval.csv"});
  c.push_back({"prior_sample", "legtrack-prior", "--quiet sample {d}/in/prior.yaml --count 2000 --out {o}/samples.csv",
               PriorIn(), {prior_yaml, prior_samples}, false, "samples.csv"});
  c.push_back({"calibrate_images", "legtrack-calibrate",
               "--quiet --target {d}/in/target.yaml --images {d}/in/images --out {o}/rig.yaml",
               {Copy("in/target.yaml", "session/calibration/cube.yaml"), Images("in/images")}, {target, image}, false,
               "rig.yaml", "rig_report.yaml"});
  c.push_back({"calibrate_detections", "legtrack-calibrate",
               "--quiet --target {d}/in/target.yaml --detections {d}/in/det --out {o}/rig.yaml",
               {Copy("in/target.yaml", "session/calibration/cube.yaml"), Copy("in/det", "cal/rig_detections")},
               {target, detections}, false, "rig.yaml", "rig_report.yaml"});
  c.push_back({"calibrate_fixed_intrinsics", "legtrack-calibrate",
               "--quiet --target {d}/in/target.yaml --detections {d}/in/det --fixed-intrinsics {d}/in/fixed.yaml "
               "--out {o}/rig.yaml",
               {Copy("in/target.yaml", "session/calibration/cube.yaml"), Copy("in/det", "cal/rig_detections"),
                Copy("in/fixed.yaml", "cal/rig.yaml")},
               {{"in/fixed.yaml", "yaml", "rig"}}, false, "rig.yaml", "rig_report.yaml"});
  c.push_back({"calibrate_detect", "legtrack-calibrate",
               "detect --quiet --target {d}/in/target.yaml --images {d}/in/images --out {o}",
               {Copy("in/target.yaml", "session/calibration/cube.yaml"), Images("in/images")}, {target, image}, true,
               "", "", /*existing_folder_ok=*/true});
  c.push_back({"calibrate_compare", "legtrack-calibrate",
               "compare --quiet {d}/in/reference.yaml {d}/in/rig.yaml --out {o}/compare.yaml",
               {Copy("in/reference.yaml", "session/rig.yaml"), Copy("in/rig.yaml", "cal/rig.yaml")},
               {{"in/reference.yaml", "yaml", "rig"}, {"in/rig.yaml", "yaml", "rig"}}, false, "compare.yaml"});
  c.push_back({"calibrate_compare_detections", "legtrack-calibrate",
               "compare --quiet {d}/in/reference.yaml {d}/in/rig.yaml --detections {d}/in/det --out {o}/compare.yaml",
               {Copy("in/reference.yaml", "session/rig.yaml"), Copy("in/rig.yaml", "cal/rig.yaml"),
                Copy("in/det", "cal/rig_detections")},
               {detections}, false, "compare.yaml"});
  c.push_back({"make_target_cube", "legtrack-calibrate", "make-target cube --quiet --dpi 100 --out {o}/cube.yaml", {}, {},
               false, "cube.yaml", "cube_px.png"});
  c.push_back({"make_target_board", "legtrack-calibrate", "make-target board --quiet --out {o}/board.yaml", {}, {}, false,
               "board.yaml", "board_front.png"});
  c.push_back({"make_target_aprilgrid", "legtrack-calibrate", "make-target aprilgrid --quiet --dpi 100 --out {o}/grid.yaml",
               {}, {}, false, "grid.yaml", "grid_front.png"});
  c.push_back({"make_target_chessboard", "legtrack-calibrate", "make-target chessboard --quiet --out {o}/chess.yaml", {},
               {}, false, "chess.yaml", "chess_front.png"});
  c.push_back({"make_target_charuco", "legtrack-calibrate", "make-target charuco --quiet --out {o}/charuco.yaml", {}, {},
               false, "charuco.yaml", "charuco_front.png"});
  c.push_back({"convert_static", "legtrack-convert",
               "--quiet --out {o} --static {d}/in/static.trc {d}/in/motion.trc",
               {Copy("in/static.trc", "session/markers/static.trc"), Copy("in/motion.trc", "session/markers/motion.trc")},
               {{"in/static.trc", "trc"}, {"in/motion.trc", "trc"}}, true, "", "", /*existing_folder_ok=*/true});
  c.push_back({"convert_model", "legtrack-convert",
               "--quiet --no-pictures --out {o} --model {d}/in/subject.yaml {d}/in/motion.trc",
               {Copy("in/subject.yaml", "session/truth/subject.yaml"), Copy("in/subject.ply", "session/truth/subject.ply"),
                Copy("in/motion.trc", "session/markers/motion.trc")},
               {{"in/subject.yaml", "yaml", "model"}}, true, "", "", true});
  c.push_back({"convert_reference", "legtrack-convert",
               "--quiet --no-pictures --out {o} --static {d}/in/static.trc --reference {d}/in/reference.mot "
               "--reference-model legtrack {d}/in/motion.trc",
               {Copy("in/static.trc", "session/markers/static.trc"), Copy("in/motion.trc", "session/markers/motion.trc"),
                Copy("in/reference.mot", "session/truth/angles.mot")},
               {{"in/reference.mot", "mot"}}, true, "", "", true});
  c.push_back({"evaluate", "legtrack-evaluate",
               "--quiet --no-pictures --tracked {d}/in/tracked.csv --reference {d}/in/reference.mot --out {o}",
               {Copy("in/tracked.csv", "session/truth/angles.csv"), Copy("in/reference.mot", "session/truth/angles.mot")},
               {{"in/tracked.csv", "csv"}, {"in/reference.mot", "mot"}}, true});
  c.push_back({"track", "legtrack-track",
               "--quiet --session {d}/in/s --rig {d}/in/s/rig.yaml --model {d}/in/s/truth/subject.yaml --no-prior "
               "--init {d}/in/s/truth/angles.csv --overlay-video false --out {o}",
               {Copy("in/s", "track_session")},
               {{"in/s/rig.yaml", "yaml", "rig"},
                {"in/s/truth/subject.yaml", "yaml", "model"},
                {"in/s/truth/angles.csv", "csv"},
                {"in/s/cam2/000001.png", "png"}},
               true});
  c.push_back({"simulate_preset", "legtrack-simulate", "--quiet --preset small --frames 2 --out {o}", {}, {}, true});
  c.push_back({"simulate_scenario", "legtrack-simulate", "--quiet --scenario {d}/in/scenario.yaml --out {o}",
               {Write("in/scenario.yaml", "preset: small\nframes: 2\noutputs: {truth_buffers: false, scan: false, "
                                          "calibration: false}\n")},
               {{"in/scenario.yaml", "yaml", "scenario"}}, true});
  return c;
}

// A file of each YAML kind, for "the wrong kind of file" (fixture paths).
const std::map<std::string, std::string>& YamlOfKind() {
  static const std::map<std::string, std::string> kinds = {
      {"target", "session/calibration/cube.yaml"}, {"rig", "cal/rig.yaml"},         {"model", "model/model.yaml"},
      {"prior", "prior/prior.yaml"},               {"scenario", "scenario.yaml"},   {"detections", "cal/rig_detections/detections.yaml"},
  };
  return kinds;
}

std::string Identifier(std::string s) {
  for (char& ch : s) {
    if (!isalnum(static_cast<unsigned char>(ch))) ch = '_';
  }
  return s;
}

}  // namespace

const std::vector<Command>& Commands() {
  static const std::vector<Command> commands = MakeCommands();
  return commands;
}

const Command& CommandNamed(const std::string& name) {
  for (const auto& c : Commands()) {
    if (c.name == name) return c;
  }
  ADD_FAILURE() << "no command " << name;
  return Commands().front();
}

std::vector<Case> CorruptInputCases() {
  std::vector<Case> out;
  for (const Command& c : Commands()) {
    for (const Input& in : c.inputs) {
      const std::string base = c.name + "_" + Identifier(fs::path(in.rel).filename().string());
      const std::string path = "{d}/" + in.rel;
      auto add = [&](const std::string& what, Step step, std::vector<std::string> expect = {},
                     std::vector<std::string> forbid = {}) {
        Case k = NewCase(base + "_" + what, c.tool, c.args, c.setup);
        k.setup.push_back(step);
        k.expect = expect.empty() ? std::vector<std::string>{path} : expect;
        k.forbid = forbid;
        out.push_back(k);
      };
      // One image fewer in a camera folder, or a sub-folder among its images, is no error.
      if (in.kind != "png") {
        add("missing", Remove(in.rel));
        add("folder", [rel = in.rel](const fs::path& d) {
          fs::remove_all(d / rel);
          fs::create_directories(d / rel / "sub");
        });
      }
      add("empty", Write(in.rel, ""));
      add("garbage", Write(in.rel, Garbage(3000)), {path}, {"unknown escape", "invalid UTF", "\\x"});
      add("truncated", Change(in.rel, Truncate(in.kind == "png" || in.kind == "ply" ? 0.5 : 0.35)));
      if (in.kind == "yaml") {
        // Two other kinds per input (a target given as a rig, model, prior ...; a rig given as a target).
        int kinds = 0;
        for (const char* kind : {"target", "rig", "prior"}) {
          if (kind == in.yaml_kind || ++kinds > 2) continue;
          const std::string fixture = YamlOfKind().at(kind);
          // A case per kind: "this is a <kind> file, not a <wanted>" is what helps.
          add(std::string("is_a_") + kind + "_file", [rel = in.rel, fixture](const fs::path& d) {
            fs::remove_all(d / rel);
            fs::copy_file(Fixtures() / fixture, d / rel);
          }, {path}, {"Add it"});
        }
      }
      if (in.kind == "csv" || in.kind == "mot") {
        add("is_a_trc_file", [rel = in.rel](const fs::path& d) {
          fs::remove_all(d / rel);
          fs::copy_file(Fixtures() / "session/markers/motion.trc", d / rel);
        });
      }
    }
  }
  return out;
}

std::vector<Case> OutputLocationCases() {
  std::vector<Case> out;
  for (const Command& c : Commands()) {
    if (!c.out_folder && c.main.empty()) continue;  // writes nothing
    auto add = [&](const std::string& what, std::string o, std::vector<Step> steps, std::vector<std::string> expect) {
      Case k = NewCase(c.name + "_" + what, c.tool, c.args, c.setup);
      k.o = o;
      k.setup.insert(k.setup.end(), steps.begin(), steps.end());
      k.expect = expect;
      out.push_back(k);
    };
    const Step user_file = Write("user_file", "a file of the user's\n");
    if (c.out_folder) {
      add("out_is_a_file", "{d}/user_file", {user_file}, {"{d}/user_file"});
      add("out_under_a_file", "{d}/user_file/out", {user_file}, {"{d}/user_file"});
      if (!c.existing_folder_ok) {
        add("out_is_a_users_folder", "{d}/users", {Write("users/notes.txt", "keep me\n")}, {"{d}/users"});
      }
    } else {
      add("out_under_a_file", "{d}/user_file", {user_file}, {"{d}/user_file"});
      add("main_output_is_a_folder", "{d}/out", {Write("out/" + c.main + "/notes.txt", "keep me\n")},
          {"{d}/out/" + c.main});
      if (!c.beside.empty()) {
        add("second_output_is_a_folder", "{d}/out", {Write("out/" + c.beside + "/notes.txt", "keep me\n")},
            {"{d}/out/" + c.beside});
      }
    }
  }
  return out;
}

}  // namespace legtrack::bad_input
