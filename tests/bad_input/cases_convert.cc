// legtrack-convert on bad input: marker recordings mislabelled, out of range, out of order, empty;
// marker sets, references and options that do not fit.
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "tests/bad_input/cases.h"

namespace legtrack::bad_input {
namespace {

const char* kTool = "legtrack-convert";
const std::string kConvert = "--quiet --no-pictures --out {o} --static {d}/in/static.trc {d}/in/motion.trc";
const std::string kMotion = "{d}/in/motion.trc";

std::vector<Step> TrcIn() {
  return {Copy("in/static.trc", "session/markers/static.trc"), Copy("in/motion.trc", "session/markers/motion.trc")};
}
std::vector<Step> With(std::vector<Step> a, std::vector<Step> b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

Case K(std::string name, std::string args, std::vector<Step> setup, std::vector<std::string> expect,
       std::vector<std::string> forbid = {}) {
  Case c = NewCase(name, kTool, args, setup);
  c.expect = expect;
  c.forbid = forbid;
  return c;
}

// Field `index` (0-based) of the TRC's third line (DataRate CameraRate NumFrames NumMarkers Units ...).
Edit TrcHeader(int index, std::string value) { return SetCell(3, '\t', index, value); }

// One data cell of a TRC (data row `row` from 0, column `col` from 0: 0 frame, 1 time, 2.. X Y Z).
Edit TrcCell(int row, int col, std::string value) {
  return MapCells(6, '\t', 0, [=](int r, int c, const std::string& cell) { return r == row && c == col ? value : cell; });
}

// The offset of the data of the C3D parameter `name` (int16 or its first word), or npos.
size_t C3dParameterData(const std::string& bytes, const std::string& name) {
  for (size_t at = bytes.find(name, 512); at != std::string::npos; at = bytes.find(name, at + 1)) {
    const int length = static_cast<signed char>(bytes[at - 2]);
    if (std::abs(length) != static_cast<int>(name.size())) continue;
    const size_t type = at + name.size() + 2;  // after the 2-byte offset to the next record
    const int dims = static_cast<unsigned char>(bytes[type + 1]);
    return type + 2 + dims;
  }
  ADD_FAILURE() << "no C3D parameter " << name;
  return std::string::npos;
}
void SetC3dWord(std::string* bytes, size_t at, unsigned value) {
  if (at == std::string::npos || at + 2 > bytes->size()) return;
  (*bytes)[at] = static_cast<char>(value & 0xff);
  (*bytes)[at + 1] = static_cast<char>((value >> 8) & 0xff);
}

Edit ScaleCoordinates(double factor) {
  return MapCells(6, '\t', 2, [factor](int, int, const std::string& cell) {
    std::ostringstream out;
    out.precision(12);
    out << std::stod(cell) * factor;
    return out.str();
  });
}

}  // namespace

std::vector<Case> ConvertCases() {
  std::vector<Case> v;
  auto motion = [&](const std::string& name, Edit edit, std::vector<std::string> expect,
                    std::vector<std::string> forbid = {}) {
    expect = Prepend(kMotion, expect);
    v.push_back(K("trc_" + name, kConvert,
                  {Copy("in/static.trc", "session/markers/static.trc"),
                   Edited("in/motion.trc", "session/markers/motion.trc", edit)},
                  expect, forbid));
  };
  // Issue 16: a TRC in metres labelled mm converted to a 0.16 m subject ("looks static").
  v.push_back(K("trc_metres_labelled_mm", kConvert,
                {Edited("in/static.trc", "session/markers/static.trc", TrcHeader(4, "mm")),
                 Edited("in/motion.trc", "session/markers/motion.trc", TrcHeader(4, "mm"))},
                {"{d}/in/", "mm"}, {"static"}));
  v.push_back(K("trc_metres_labelled_mm_without_static", "--quiet --no-pictures --out {o} {d}/in/motion.trc",
                {Edited("in/motion.trc", "session/markers/motion.trc", TrcHeader(4, "mm"))}, {kMotion, "mm"}));
  // The opposite mistake (caught already).
  v.push_back(K("trc_millimetres_labelled_m", kConvert,
                {Edited("in/static.trc", "session/markers/static.trc", ScaleCoordinates(1000)),
                 Edited("in/motion.trc", "session/markers/motion.trc", ScaleCoordinates(1000))},
                {"{d}/in/"}));
  v.push_back(K("trc_units_unknown", kConvert,
                {Copy("in/static.trc", "session/markers/static.trc"),
                 Edited("in/motion.trc", "session/markers/motion.trc", TrcHeader(4, "furlongs"))},
                {kMotion, "furlongs"}));
  // Issue 16: inf was dropped without a word; time running backwards was accepted.
  motion("value_inf", TrcCell(3, 5, "inf"), {"line 10"});
  motion("value_1e300", TrcCell(3, 5, "1e300"), {"line 10"});
  motion("value_not_a_number", TrcCell(3, 5, "abc"), {"line 10"});
  motion("time_backwards", TrcCell(4, 1, "0.001"), {"line 11"});
  motion("time_repeated", [](const std::string& t) { return TrcCell(4, 1, "0.025")(TrcCell(3, 1, "0.025")(t)); },
         {"line 11"});
  motion("time_not_a_number", TrcCell(2, 1, "soon"), {"line 9"});
  motion("frame_number_not_a_number", TrcCell(2, 0, "x"), {"line 9"});
  // Issue 16: a 0-frame TRC said "markers match no marker set".
  motion("zero_frames", [](const std::string& t) { return TrcHeader(2, "0")(KeepLines(6)(t)); }, {"frame"},
         {"match no marker set"});
  motion("header_only", KeepLines(5), {}, {"match no marker set"});
  // The hint must be something the user can do (not a library option the tool does not offer).
  motion("num_frames_more_than_the_rows", TrcHeader(2, "40"), {"NumFrames"}, {"require_header_frame_count"});
  motion("num_markers_wrong", TrcHeader(3, "15"), {"NumMarkers"});
  motion("data_rate_zero", TrcHeader(0, "0"), {"DataRate"});
  motion("data_rate_negative", TrcHeader(0, "-120"), {"DataRate"});
  motion("data_rate_text", TrcHeader(0, "fast"), {"DataRate"});
  // A DataRate that contradicts the time column is no error: the rows' times govern, and OpenSim's own
  // downsampled std_walking2_markers.trc says DataRate 250 over rows 0.04 s apart.
  motion("duplicate_marker_name", ReplaceFirst("\tLASI\t", "\tRASI\t"), {"RASI"});
  motion("no_known_markers", [](const std::string& t) {
    std::string out = t;
    for (const char* m : {"RASI", "LASI", "RPSI", "LPSI", "RTHI", "LTHI", "RKNE", "LKNE"}) {
      out = ReplaceAll(std::string("\t") + m + "\t", std::string("\tXX") + m + "\t")(out);
    }
    return out;
  }, {"marker set"});
  motion("not_a_trc_first_line", ReplaceFirst("PathFileType", "PathFile"), {"line 1"});
  motion("xyz_labels_missing", ReplaceLines(5, 5, "\t"), {"line 5"});
  motion("crlf_line_ends_and_truncated", [](const std::string& t) {
    std::string out;
    for (char ch : t.substr(0, t.size() * 2 / 3)) out += ch == '\n' ? std::string("\r\n") : std::string(1, ch);
    return out;
  }, {});
  // C3D (shared data when present; the garbage one is made here).
  v.push_back(K("c3d_garbage", "--quiet --no-pictures --out {o} {d}/in/motion.c3d",
                {Write("in/motion.c3d", Garbage(4000))}, {"{d}/in/motion.c3d"}));
  v.push_back(K("c3d_ten_bytes", "--quiet --no-pictures --out {o} {d}/in/motion.c3d",
                {Write("in/motion.c3d", "0123456789")}, {"{d}/in/motion.c3d"}));
  const std::string c3d = "mocap/vicon_pig_flatFoot/PiG_Calibration3_FF.c3d";
  v.push_back(K("c3d_truncated", "--quiet --no-pictures --out {o} {d}/in/trial.c3d",
                {CopyShared("in/trial.c3d", c3d, Truncate(0.5))}, {"{d}/in/trial.c3d"}));
  v.push_back(K("c3d_zero_frames", "--quiet --no-pictures --out {o} {d}/in/trial.c3d",
                {CopyShared("in/trial.c3d", c3d, [](const std::string& bytes) {
                  // No frame: the header's last frame one before its first, POINT:FRAMES 0 and
                  // TRIAL:ACTUAL_END_FIELD one before ACTUAL_START_FIELD (Intel byte order, as this file).
                  std::string out = bytes;
                  const unsigned first = static_cast<unsigned char>(out[6]) | (static_cast<unsigned char>(out[7]) << 8);
                  SetC3dWord(&out, 8, first - 1);
                  SetC3dWord(&out, C3dParameterData(out, "FRAMES"), 0);
                  SetC3dWord(&out, C3dParameterData(out, "ACTUAL_END_FIELD"), first - 1);
                  return out;
                })},
                {"{d}/in/trial.c3d", "frame"}, {"match no marker set"}));
  v.push_back(K("trial_extension_unknown", "--quiet --no-pictures --out {o} {d}/in/motion.txt",
                {Copy("in/motion.txt", "session/markers/motion.trc")}, {"{d}/in/motion.txt"}));
  v.push_back(K("trial_is_an_angles_csv_named_trc", "--quiet --no-pictures --out {o} {d}/in/motion.trc",
                {Copy("in/motion.trc", "pose/angles.csv")}, {kMotion}));
  v.push_back(K("trial_is_a_folder", "--quiet --no-pictures --out {o} {d}/in/motion.trc", {MakeDir("in/motion.trc")},
                {kMotion}));
  v.push_back(K("no_trials", "--quiet --out {o}", {}, {"trial"}));
  v.push_back(K("no_out_option", "--quiet {d}/in/motion.trc", TrcIn(), {"--out"}));
  v.push_back(K("two_trials_with_one_name", "--quiet --no-pictures --out {o} {d}/in/a/motion.trc {d}/in/b/motion.trc",
                {Copy("in/a/motion.trc", "session/markers/motion.trc"), Copy("in/b/motion.trc", "session/markers/motion.trc")},
                {"motion"}));
  v.push_back(K("more_statics_than_trials",
                "--quiet --no-pictures --out {o} --static {d}/in/static.trc --static {d}/in/static.trc {d}/in/motion.trc",
                TrcIn(), {"--static"}));
  v.push_back(K("static_trial_zero_frames", kConvert,
                {Edited("in/static.trc", "session/markers/static.trc",
                        [](const std::string& t) { return TrcHeader(2, "0")(KeepLines(6)(t)); }),
                 Copy("in/motion.trc", "session/markers/motion.trc")},
                {"{d}/in/static.trc"}, {"match no marker set"}));
  // Marker sets.
  v.push_back(K("marker_set_unknown_name", kConvert + " --marker-set no_such_set", TrcIn(), {"no_such_set"}));
  v.push_back(K("marker_set_file_garbage", kConvert + " --marker-set {d}/in/set.yaml",
                With(TrcIn(), {Write("in/set.yaml", Garbage(2000))}), {"{d}/in/set.yaml"}, {"unknown escape"}));
  v.push_back(K("marker_set_file_is_a_target", kConvert + " --marker-set {d}/in/set.yaml",
                With(TrcIn(), {Copy("in/set.yaml", "session/calibration/cube.yaml")}), {"{d}/in/set.yaml"}, {"Add it"}));
  v.push_back(K("marker_set_file_missing", kConvert + " --marker-set {d}/in/set.yaml", TrcIn(), {"{d}/in/set.yaml"}));
  // References.
  const std::string with_reference = kConvert + " --reference {d}/in/reference.mot";
  auto reference = [&](const std::string& name, Edit edit, std::vector<std::string> expect) {
    expect = Prepend("{d}/in/reference.mot", expect);
    v.push_back(K("reference_" + name, with_reference,
                  With(TrcIn(), {Edited("in/reference.mot", "session/truth/angles.mot", edit)}), expect));
  };
  reference("no_time_column", ReplaceFirst("time\t", "when\t"), {"time"});
  reference("times_miss_the_trial", MapCells(11, '\t', 0, [](int, int c, const std::string& cell) {
              return c == 0 ? std::to_string(std::stod(cell) + 100) : cell;
            }), {"time"});
  reference("no_joint_columns", [](const std::string& t) {
    std::string out = t;
    for (const char* j : {"hip_flexion", "hip_adduction", "hip_rotation", "knee_angle", "ankle_angle", "subtalar_angle"}) {
      out = ReplaceAll(j, std::string("zz_") + j)(out);
    }
    return out;
  }, {"column"});
  reference("in_degrees_not_yes_or_no", ReplaceFirst("inDegrees=yes", "inDegrees=maybe"), {"inDegrees"});
  reference("value_not_a_number", MapCells(11, '\t', 0, [](int r, int c, const std::string& cell) {
              return r == 2 && c == 8 ? std::string("abc") : cell;
            }), {"line"});
  v.push_back(K("reference_missing", with_reference, TrcIn(), {"{d}/in/reference.mot"}));
  v.push_back(K("reference_is_a_trc", with_reference,
                With(TrcIn(), {Copy("in/reference.mot", "session/markers/motion.trc")}), {"{d}/in/reference.mot"}));
  v.push_back(K("two_references_for_one_trial",
                with_reference + " --reference {d}/in/reference.mot",
                With(TrcIn(), {Copy("in/reference.mot", "session/truth/angles.mot")}), {"--reference"}));
  // Options out of range.
  const std::pair<const char*, const char*> bad_options[] = {
      {"cutoff_negative", "--cutoff -5"},          {"cutoff_above_nyquist", "--cutoff 100"},
      {"rate_zero", "--rate 0"},                   {"rate_negative", "--rate -60"},
      {"rate_nan", "--rate nan"},                  {"knee_width_negative", "--knee-width -0.1"},
      {"knee_width_2_m", "--knee-width 2"},        {"ankle_width_zero", "--ankle-width 0"},
      {"hip_centre_unknown", "--hip-centre guess"}, {"joint_targets_unknown", "--joint-targets magic"},
      {"osim_reading_unknown", "--osim-reading raw"}, {"reference_model_unknown", "--reference-model gait9999"},
      {"lock_unknown_joint", "--lock elbow_flexion_r"},
  };
  for (const auto& [name, option] : bad_options) {
    const std::string text = option;
    const std::string value = text.substr(text.find(' ') + 1);
    const std::string flag = text.substr(0, text.find(' '));
    v.push_back(K(std::string("option_") + name, kConvert + " " + option, TrcIn(),
                  {value.find_first_not_of("-0123456789.") == std::string::npos || value == "nan" ? OptionNamed(flag) : value}));
  }
  v.push_back(K("option_free_and_locked_lumbar", kConvert + " --free-lumbar --lock-lumbar", TrcIn(), {"lumbar"}));
  v.push_back(K("model_osim_missing", "--quiet --no-pictures --out {o} --model {d}/in/subject.osim {d}/in/motion.trc",
                TrcIn(), {"{d}/in/subject.osim"}));
  v.push_back(K("model_osim_garbage", "--quiet --no-pictures --out {o} --model {d}/in/subject.osim {d}/in/motion.trc",
                With(TrcIn(), {Write("in/subject.osim", Garbage(3000))}), {"{d}/in/subject.osim"}));
  v.push_back(K("model_osim_is_a_trc", "--quiet --no-pictures --out {o} --model {d}/in/subject.osim {d}/in/motion.trc",
                With(TrcIn(), {Copy("in/subject.osim", "session/markers/static.trc")}), {"{d}/in/subject.osim"}));
  v.push_back(K("ik_setup_missing", kConvert + " --ik-setup {d}/in/setup.xml", TrcIn(), {"{d}/in/setup.xml"}));
  v.push_back(K("ik_setup_garbage", kConvert + " --ik-setup {d}/in/setup.xml",
                With(TrcIn(), {Write("in/setup.xml", Garbage(1000))}), {"{d}/in/setup.xml"}));
  return v;
}

}  // namespace legtrack::bad_input
