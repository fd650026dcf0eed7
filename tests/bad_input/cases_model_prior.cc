// legtrack-model and legtrack-prior on bad input: measures and options out of range, angles in
// degrees where radians are expected, values that are not finite, files that do not fit.
#include <sstream>

#include "tests/bad_input/cases.h"

namespace legtrack::bad_input {
namespace {

std::vector<Step> With(std::vector<Step> a, std::vector<Step> b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
std::vector<Step> ModelIn() { return {Copy("in/model.yaml", "model/model.yaml"), Copy("in/model.ply", "model/model.ply")}; }
std::vector<Step> PriorIn() {
  return {Copy("in/prior.yaml", "prior/prior.yaml"), Copy("in/prior.samples.csv", "prior/prior.samples.csv")};
}

Case K(std::string name, std::string tool, std::string args, std::vector<Step> setup, std::vector<std::string> expect,
       std::vector<std::string> forbid = {}) {
  Case c = NewCase(name, tool, args, setup);
  c.expect = expect;
  c.forbid = forbid;
  return c;
}

// The angles CSV of legtrack-model pose (frame, time, 6 pelvis, 12 joints): joints from column 8.
Edit JointsTimes(double factor) {
  return MapCells(1, ',', 8, [factor](int, int, const std::string& cell) {
    std::ostringstream out;
    out.precision(12);
    out << std::stod(cell) * factor;
    return out.str();
  });
}
Edit CsvCell(int row, int col, std::string value) {
  return MapCells(1, ',', 0, [=](int r, int c, const std::string& cell) { return r == row && c == col ? value : cell; });
}
// The column named `name` removed from the header and every row.
Edit DropColumn(std::string name) {
  return [name](const std::string& text) {
    std::istringstream in(text);
    std::string line, out, header;
    std::getline(in, header);
    std::string cell;
    std::istringstream h(header);
    int drop = -1;
    for (int i = 0; std::getline(h, cell, ','); ++i) {
      if (cell == name) drop = i;
    }
    auto without = [drop](const std::string& row) {
      std::istringstream r(row);
      std::string c, joined;
      bool first = true;
      for (int i = 0; std::getline(r, c, ','); ++i) {
        if (i == drop) continue;
        joined += (first ? "" : ",") + c;
        first = false;
      }
      return joined;
    };
    out = without(header) + "\n";
    while (std::getline(in, line)) out += without(line) + "\n";
    return out;
  };
}
const double kDegrees = 57.29577951308232;

}  // namespace

std::vector<Case> ModelCases() {
  std::vector<Case> v;
  const char* tool = "legtrack-model";
  const std::string measured = "--quiet measured --out {o}/model.yaml ";
  const std::pair<const char*, const char*> bad_measures[] = {
      {"height_zero", "--height 0 --mass 65"},          {"height_negative", "--height -1.7 --mass 65"},
      {"height_in_cm", "--height 170 --mass 65"},       {"height_nan", "--height nan --mass 65"},
      {"height_inf", "--height inf --mass 65"},         {"mass_zero", "--height 1.7 --mass 0"},
      {"mass_negative", "--height 1.7 --mass -65"},     {"mass_1e6", "--height 1.7 --mass 1e6"},
      {"thigh_length_longer_than_the_body", "--height 1.7 --mass 65 --thigh-length 2"},
      {"thigh_length_negative", "--height 1.7 --mass 65 --thigh-length -0.4"},
      {"shank_length_negative", "--height 1.7 --mass 65 --shank-length -0.4"},
      {"foot_length_1_m", "--height 1.7 --mass 65 --foot-length 1"},
      {"hip_width_wider_than_tall", "--height 1.7 --mass 65 --hip-width 2"},
      {"pelvis_girth_negative", "--height 1.7 --mass 65 --pelvis-girth -1"},
      {"thigh_girth_negative", "--height 1.7 --mass 65 --thigh-girth -0.5"},
      {"ankle_height_above_the_knee", "--height 1.7 --mass 65 --ankle-height 0.9"},
  };
  for (const auto& [name, options] : bad_measures) {
    std::string text = options;
    // The option named: the one out of range is the last of the list but for height and mass.
    std::string flag = text.substr(text.rfind("--"), text.find(' ', text.rfind("--")) - text.rfind("--"));
    if (std::string(name).rfind("height", 0) == 0) flag = "--height";
    v.push_back(K(std::string("measured_") + name, tool, measured + options, {}, {OptionNamed(flag)}));
  }
  v.push_back(K("measured_no_height", tool, measured + "--mass 65", {}, {"--height"}));
  v.push_back(K("measured_height_text", tool, measured + "--height tall --mass 65", {}, {"--height"}));
  const std::pair<const char*, const char*> bad_mesh[] = {
      {"points_around_2", "--points-around 2"},      {"points_around_zero", "--points-around 0"},
      {"points_around_negative", "--points-around -8"}, {"points_around_1e8", "--points-around 100000000"},
      {"thigh_rings_zero", "--thigh-rings 0"},       {"pelvis_rings_1e7", "--pelvis-rings 10000000"},
      {"foot_rings_negative", "--foot-rings -1"},
  };
  for (const auto& [name, option] : bad_mesh) {
    const std::string flag = std::string(option).substr(0, std::string(option).find(' '));
    Case c = K(std::string("generic_") + name, tool, std::string("--quiet generic --out {o}/model.yaml ") + option, {},
               {OptionNamed(flag)});
    c.timeout = 20;
    v.push_back(c);
  }
  // pose: options rejected before anything is written (issue 16: pose wrote outputs, then rejected an option).
  const std::string pose = "--quiet pose --model {d}/in/model.yaml --out {o} ";
  const std::pair<const char*, const char*> bad_pose[] = {
      {"motion_unknown", "--motion running"},      {"cycles_zero", "--cycles 0"},
      {"cycles_negative", "--cycles -2"},          {"cycles_1e6", "--cycles 1000000"},
      {"rate_zero", "--rate 0"},                   {"rate_negative", "--rate -60"},
      {"rate_1e9", "--rate 1e9"},                  {"speed_negative", "--speed -1"},
      {"speed_1e300", "--speed 1e300"},            {"speed_nan", "--speed nan"},
      {"every_zero", "--every 0"},                 {"picture_poses_negative", "--picture-poses -1"},
      {"picture_poses_1e6", "--picture-poses 1000000"},
  };
  for (const auto& [name, option] : bad_pose) {
    const std::string text = option;
    const std::string flag = text.substr(0, text.find(' '));
    std::string args = pose + option;
    if (flag != "--motion") args += " --motion walking";
    if (flag != "--cycles") args += " --cycles 1";
    // The message may name the option or the field it sets (--rate: motion.sample_rate).
    const std::string named = flag == "--motion"          ? std::string("running")
                              : flag == "--rate"         ? std::string("--rate OR sample_rate")
                              : flag == "--picture-poses" ? std::string("picture-poses OR num_poses")
                                                         : OptionNamed(flag);
    Case c = K(std::string("pose_") + name, tool, args, ModelIn(), {named});
    c.timeout = 20;
    v.push_back(c);
  }
  v.push_back(K("pose_both_csv_and_motion", tool,
                "--quiet pose --model {d}/in/model.yaml --motion walking --pose-csv {d}/in/angles.csv --out {o}",
                With(ModelIn(), {Copy("in/angles.csv", "pose/angles.csv")}), {"--motion"}));
  v.push_back(K("pose_neither_csv_nor_motion", tool, "--quiet pose --model {d}/in/model.yaml --out {o}", ModelIn(),
                {"--motion"}));
  // pose --pose-csv: angles that cannot be (issue 16: degrees and 1e300 passed).
  const std::string pose_csv = "--quiet pose --model {d}/in/model.yaml --pose-csv {d}/in/angles.csv --every 20 --out {o}";
  auto angles = [&](const std::string& name, Edit edit, std::vector<std::string> expect) {
    expect = Prepend("{d}/in/angles.csv", expect);
    v.push_back(K("pose_csv_" + name, tool, pose_csv, With(ModelIn(), {Edited("in/angles.csv", "pose/angles.csv", edit)}),
                  expect));
  };
  angles("in_degrees", JointsTimes(kDegrees), {"degrees"});
  angles("value_1e300", CsvCell(3, 11, "1e300"), {"line 5", "knee_angle_r"});
  angles("value_inf", CsvCell(3, 11, "inf"), {"line 5", "knee_angle_r"});
  angles("value_nan", CsvCell(3, 11, "nan"), {"line 5", "knee_angle_r"});
  angles("value_text", CsvCell(3, 11, "bent"), {"line 5", "knee_angle_r"});
  angles("missing_a_joint_column", DropColumn("knee_angle_l"), {"knee_angle_l"});
  angles("header_only", KeepLines(1), {"row"});
  angles("time_backwards", CsvCell(5, 1, "0.01"), {"line 7", "time"});
  angles("row_with_fewer_cells", [](const std::string& t) {
    std::string out = t;
    const size_t third = out.find('\n', out.find('\n', out.find('\n') + 1) + 1);
    out.erase(out.rfind(',', third), third - out.rfind(',', third));
    return out;
  }, {"line 3"});
  angles("semicolons_for_commas", ReplaceAll(",", ";"), {});
  // Model files that cannot be.
  auto model = [&](const std::string& name, Edit edit, std::vector<std::string> expect) {
    expect = Prepend("{d}/in/model.yaml", expect);
    v.push_back(K("pose_model_" + name, tool, pose + "--motion walking --cycles 1 --every 20",
                  {Edited("in/model.yaml", "model/model.yaml", edit), Copy("in/model.ply", "model/model.ply")}, expect));
  };
  model("version_99", ReplaceFirst("version: 1\n", "version: 99\n"), {"version"});
  model("format_other", ReplaceFirst("format: legtrack_leg_model", "format: something_else"), {"format"});
  model("joint_limits_reversed",
        ReplaceFirst("limits: [-0.5235987755982988, 2.0943951023931953]", "limits: [2.0943951023931953, -0.5235987755982988]"),
        {"limits"});
  model("joint_axis_zero", ReplaceFirst("axis: [0, -1, 0]", "axis: [0, 0, 0]"), {"axis"});
  model("segment_length_negative", ReplaceFirst("length: 0.4287500000000001", "length: -0.43"), {"length"});
  model("parent_unknown", ReplaceFirst("parent: thigh_r", "parent: torso"), {"torso"});
  v.push_back(K("pose_model_mesh_file_missing", tool, pose + "--motion walking --cycles 1 --every 20",
                {Edited("in/model.yaml", "model/model.yaml", ReplaceFirst("mesh: model.ply", "mesh: nowhere.ply"))},
                {"{d}/in/nowhere.ply"}));
  return v;
}

std::vector<Case> PriorCases() {
  std::vector<Case> v;
  const char* tool = "legtrack-prior";
  const std::string build = "--quiet build --out {o}/prior.yaml {d}/in/a.csv";
  auto input = [&](const std::string& name, Edit edit, std::vector<std::string> expect) {
    expect = Prepend("{d}/in/a.csv", expect);
    v.push_back(K("build_" + name, tool, build, {Edited("in/a.csv", "pose/angles.csv", edit)}, expect));
  };
  // Issue 16: degrees where radians are expected passed (sigma 313 degrees); 1e300 passed into a prior.
  input("angles_in_degrees", JointsTimes(kDegrees), {"degrees"});
  input("value_1e300", CsvCell(3, 11, "1e300"), {"line 5", "knee_angle_r"});
  input("value_inf", CsvCell(3, 11, "inf"), {"line 5", "knee_angle_r"});
  input("value_nan", CsvCell(3, 11, "nan"), {"line 5", "knee_angle_r"});
  input("value_text", CsvCell(3, 11, "bent"), {"line 5", "knee_angle_r"});
  input("header_only", KeepLines(1), {"row"});
  input("one_row", KeepLines(2), {"sample OR row"});
  input("no_joint_columns", [](const std::string&) { return std::string("a,b,c\n1,2,3\n4,5,6\n"); }, {"column"});
  input("time_backwards", CsvCell(5, 1, "0.01"), {"line 7", "time"});
  v.push_back(K("build_no_inputs", tool, "--quiet build --out {o}/prior.yaml", {}, {"files"}));
  v.push_back(K("build_input_extension_unknown", tool, "--quiet build --out {o}/prior.yaml {d}/in/a.txt",
                {Copy("in/a.txt", "pose/angles.csv")}, {"{d}/in/a.txt"}));
  v.push_back(K("build_input_is_a_trc", tool, "--quiet build --out {o}/prior.yaml {d}/in/a.trc",
                {Copy("in/a.trc", "session/markers/motion.trc")}, {"{d}/in/a.trc"}));
  v.push_back(K("build_mot_in_degrees_labelled_radians", tool, "--quiet build --out {o}/prior.yaml {d}/in/b.mot",
                {Edited("in/b.mot", "session/truth/angles.mot", ReplaceFirst("inDegrees=yes", "inDegrees=no"))},
                {"{d}/in/b.mot", "inDegrees"}));
  const std::pair<const char*, const char*> bad_build[] = {
      {"rate_zero", "--rate 0"},                 {"rate_negative", "--rate -60"},
      {"rate_nan", "--rate nan"},                {"csv_rate_negative", "--csv-rate -1"},
      {"joints_unknown", "--joints elbow_r"},    {"sigma_rule_unknown", "--sigma-rule guess"},
      {"sigma_negative", "--sigma-rule fixed --sigma -0.1"}, {"sigma_zero", "--sigma-rule fixed --sigma 0"},
      {"sigma_in_degrees", "--sigma-rule fixed --sigma 5"},
      {"source_model_unknown", "--source-model gait9999"},
  };
  for (const auto& [name, option] : bad_build) {
    const std::string text = option;
    const std::string value = text.substr(text.rfind(' ') + 1);
    const std::string flag = text.substr(text.rfind("--"), text.find(' ', text.rfind("--")) - text.rfind("--"));
    const bool word = value.find_first_not_of("-0123456789.") != std::string::npos && value != "nan" && value != "fixed";
    v.push_back(K(std::string("build_option_") + name, tool, build + " " + option,
                  {Copy("in/a.csv", "pose/angles.csv")}, {word ? value : OptionNamed(flag)}));
  }
  v.push_back(K("build_option_sigma_rule_fixed_without_sigma", tool, build + " --sigma-rule fixed",
                {Copy("in/a.csv", "pose/angles.csv")}, {"--sigma"}));
  // Prior files that cannot be.
  auto prior = [&](const std::string& name, const std::string& command, std::vector<Step> steps,
                   std::vector<std::string> expect) {
    v.push_back(K(name, tool, command, steps, expect));
  };
  const std::string info = "--quiet info {d}/in/prior.yaml";
  auto prior_edit = [&](const std::string& name, Edit edit, std::vector<std::string> expect) {
    expect = Prepend("{d}/in/prior.yaml", expect);
    prior("info_prior_" + name, info,
          {Edited("in/prior.yaml", "prior/prior.yaml", edit), Copy("in/prior.samples.csv", "prior/prior.samples.csv")},
          expect);
  };
  prior_edit("sigma_negative", [](const std::string& t) {
    std::string out = t;
    const size_t at = out.find("sigma: ") + 7;
    out.replace(at, out.find('\n', at) - at, "-0.09");
    return out;
  }, {"sigma"});
  prior_edit("sigma_missing", [](const std::string& t) {
    std::string out = t;
    const size_t at = out.find("\nsigma: ") + 1;
    out.erase(at, out.find('\n', at) + 1 - at);
    return out;
  }, {"sigma"});
  prior_edit("num_samples_wrong", [](const std::string& t) {
    std::string out = t;
    const size_t at = out.find("num_samples: ") + 13;
    out.replace(at, out.find('\n', at) - at, "99999");
    return out;
  }, {"num_samples"});
  prior_edit("joint_unknown", ReplaceFirst("hip_flexion_r,", "elbow_r,"), {});
  prior("info_prior_samples_file_elsewhere", info,
        {Edited("in/prior.yaml", "prior/prior.yaml", ReplaceFirst("samples: prior.samples.csv", "samples: gone.csv"))},
        {"{d}/in/gone.csv"});
  prior("info_samples_with_a_text_cell", info,
        {Copy("in/prior.yaml", "prior/prior.yaml"),
         Edited("in/prior.samples.csv", "prior/prior.samples.csv",
                MapCells(2, ',', 0, [](int r, int c, const std::string& cell) { return r == 3 && c == 3 ? std::string("x") : cell; }))},
        {"{d}/in/prior.samples.csv", "line 6"});
  // eval (issue 16: queries in degrees passed).
  const std::string eval = "--quiet eval {d}/in/prior.yaml {d}/in/q.csv --out {o}/eval.csv";
  auto query = [&](const std::string& name, Edit edit, std::vector<std::string> expect) {
    expect = Prepend("{d}/in/q.csv", expect);
    v.push_back(K("eval_queries_" + name, tool, eval, With(PriorIn(), {Edited("in/q.csv", "pose/angles.csv", edit)}),
                  expect));
  };
  query("in_degrees", JointsTimes(kDegrees), {"degrees"});
  query("value_1e300", CsvCell(3, 11, "1e300"), {"line 5", "knee_angle_r"});
  query("value_text", CsvCell(3, 11, "bent"), {"line 5", "knee_angle_r"});
  query("missing_a_joint_column", DropColumn("hip_flexion_l"), {"hip_flexion_l"});
  const std::pair<const char*, const char*> bad_eval[] = {
      {"search_unknown", "--search fastest"}, {"tolerance_negative", "--tolerance -1"},
      {"threads_negative", "--threads -1"},   {"tolerance_nan", "--tolerance nan"},
  };
  for (const auto& [name, option] : bad_eval) {
    const std::string text = option;
    const std::string value = text.substr(text.find(' ') + 1);
    const std::string flag = text.substr(0, text.find(' '));
    v.push_back(K(std::string("eval_option_") + name, tool, eval + " " + option,
                  With(PriorIn(), {Copy("in/q.csv", "pose/angles.csv")}), {name[0] == 's' ? value : OptionNamed(flag)}));
  }
  // sample (issue 16: --count 2000000000 ended in std::bad_alloc).
  const std::string sample = "--quiet sample {d}/in/prior.yaml --out {o}/s.csv ";
  for (const auto& [name, option] : std::vector<std::pair<std::string, std::string>>{
           {"count_2e9", "--count 2000000000"}, {"count_zero", "--count 0"}, {"count_negative", "--count -5"},
           {"count_text", "--count many"}}) {
    Case c = K("sample_" + name, tool, sample + option, PriorIn(), {OptionNamed(option.substr(0, option.find(' ')))});
    c.timeout = 20;
    v.push_back(c);
  }
  v.push_back(K("no_subcommand", tool, "--quiet", {}, {"subcommand"}));
  v.push_back(K("subcommand_unknown", tool, "--quiet fit {d}/in/a.csv", {}, {"fit OR subcommand"}));
  return v;
}

}  // namespace legtrack::bad_input
