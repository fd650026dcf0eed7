// legtrack-simulate on bad input: options and scenario keys out of range, files that do not fit,
// output places that are not a session of its own (issue 16: --overwrite deleted a user's folder).
#include "tests/bad_input/cases.h"

namespace legtrack::bad_input {
namespace {

Case K(std::string name, std::string args, std::vector<Step> setup, std::vector<std::string> expect,
       std::vector<std::string> forbid = {}) {
  Case c = NewCase(name, "legtrack-simulate", args, setup);
  c.expect = expect;
  c.forbid = forbid;
  return c;
}

const std::string kScenarioBase =
    "preset: small\nframes: 2\noutputs: {truth_buffers: false, scan: false, calibration: false}\n";

}  // namespace

std::vector<Case> SimulateCases() {
  std::vector<Case> v;
  const std::string preset = "--quiet --preset small --out {o} ";
  const std::pair<const char*, const char*> bad_options[] = {
      {"frames_zero", "--frames 0"},           {"frames_negative", "--frames -3"},
      {"frames_1e8", "--frames 100000000"},    {"size_zero", "--size 0x0"},
      {"size_text", "--size big"},             {"size_one_number", "--size 640"},
      {"size_1e5_squared", "--size 100000x100000"}, {"threads_negative", "--threads -1"},
  };
  for (const auto& [name, option] : bad_options) {
    const std::string flag = std::string(option).substr(0, std::string(option).find(' '));
    Case c = K(std::string("option_") + name, preset + option + (flag == "--frames" ? "" : " --frames 2"), {},
               {OptionNamed(flag)});
    c.timeout = 20;
    v.push_back(c);
  }
  v.push_back(K("preset_unknown", "--quiet --preset tiny --out {o}", {}, {"tiny"}));
  v.push_back(K("neither_scenario_nor_preset", "--quiet --out {o}", {}, {"--preset"}));
  v.push_back(K("both_scenario_and_preset", "--quiet --preset small --scenario {d}/in/s.yaml --out {o}",
                {Write("in/s.yaml", kScenarioBase)}, {"--scenario"}));
  v.push_back(K("no_out_option", "--quiet --preset small", {}, {"--out"}));
  // Issue 16: --overwrite deleted whatever was at --out.
  Case users_folder = K("overwrite_a_users_folder", "--quiet --overwrite --preset small --frames 2 --out {d}/mine",
                        {Write("mine/thesis.tex", "years of work\n"), Write("mine/data/trial1.trc", "PathFileType\n")},
                        {"{d}/mine"});
  v.push_back(users_folder);
  v.push_back(K("overwrite_a_users_file", "--quiet --overwrite --preset small --frames 2 --out {d}/mine.txt",
                {Write("mine.txt", "years of work\n")}, {"{d}/mine.txt"}));
  v.push_back(K("overwrite_a_folder_with_a_session_yaml_of_the_users",
                "--quiet --overwrite --preset small --frames 2 --out {d}/mine",
                {Write("mine/session.yaml", "my own notes\n"), Write("mine/notes.txt", "keep\n")}, {"{d}/mine"}));
  v.push_back(K("out_is_an_earlier_session_without_overwrite", "--quiet --preset small --frames 2 --out {d}/session",
                {Copy("session", "session")}, {"{d}/session", "overwrit"}));
  // Scenario files.
  auto scenario = [&](const std::string& name, const std::string& extra, std::vector<std::string> expect) {
    expect = Prepend("{d}/in/s.yaml", expect);
    Case c = K("scenario_" + name, "--quiet --scenario {d}/in/s.yaml --out {o}", {Write("in/s.yaml", kScenarioBase + extra)},
               expect);
    c.timeout = 20;
    v.push_back(c);
  };
  scenario("unknown_key", "frmaes: 5\n", {"frmaes"});
  scenario("frames_text", "frame_rate: fast\n", {"frame_rate"});
  scenario("frame_rate_zero", "frame_rate: 0\n", {"frame_rate"});
  scenario("image_size_zero", "image_size: [0, 0]\n", {"image_size"});
  scenario("image_size_huge", "image_size: [100000, 100000]\n", {"image_size"});
  scenario("motion_source_unknown", "motion: {source: running}\n", {"running"});
  // A file the scenario names: the message names that file (the scenario's key would help too).
  v.push_back(K("scenario_motion_file_missing", "--quiet --scenario {d}/in/s.yaml --out {o}",
                {Write("in/s.yaml", kScenarioBase + "motion: {source: file, file: nowhere.csv}\n")},
                {"{d}/in/nowhere.csv"}));
  v.push_back(K("scenario_rig_file_missing", "--quiet --scenario {d}/in/s.yaml --out {o}",
                {Write("in/s.yaml", kScenarioBase + "rig: {file: nowhere.yaml}\n")}, {"{d}/in/nowhere.yaml"}));
  scenario("disturbance_preset_unknown", "disturbances: {preset: fog}\n", {"fog"});
  scenario("calibration_views_negative", "calibration: {num_views: -1}\n", {"num_views"});
  scenario("subject_height_zero", "subject: {anthropometry: {height: 0, mass: 60}}\n", {"height"});
  scenario("subject_height_in_cm", "subject: {anthropometry: {height: 166, mass: 60}}\n", {"height"});
  scenario("markers_rate_zero", "markers: {frame_rate: 0}\n", {"frame_rate"});
  scenario("noise_fraction_above_1", "disturbances: {pixel_noise: {fraction: 1.5}}\n", {"fraction"});
  scenario("colour_out_of_range", "subject: {suit_rgb: [300, 0, 0]}\n", {"suit_rgb"});
  v.push_back(K("scenario_preset_unknown", "--quiet --scenario {d}/in/s.yaml --out {o}",
                {Write("in/s.yaml", "preset: tiny\nframes: 2\n")}, {"{d}/in/s.yaml", "tiny"}));
  v.push_back(K("scenario_motion_file_garbage", "--quiet --scenario {d}/in/s.yaml --out {o}",
                {Write("in/s.yaml", kScenarioBase + "motion: {source: file, file: angles.csv}\n"),
                 Write("in/angles.csv", Garbage(2000))},
                {"{d}/in/angles.csv"}));
  v.push_back(K("scenario_motion_file_in_degrees", "--quiet --scenario {d}/in/s.yaml --out {o}",
                {Write("in/s.yaml", kScenarioBase + "motion: {source: file, file: angles.csv}\n"),
                 Edited("in/angles.csv", "pose/angles.csv",
                        MapCells(1, ',', 8, [](int, int, const std::string& cell) {
                          return std::to_string(std::stod(cell) * 57.29577951308232);
                        }))},
                {"{d}/in/angles.csv", "degrees"}));
  v.push_back(K("scenario_rig_file_is_a_target", "--quiet --scenario {d}/in/s.yaml --out {o}",
                {Write("in/s.yaml", kScenarioBase + "rig: {file: rig.yaml}\n"),
                 Copy("in/rig.yaml", "session/calibration/cube.yaml")},
                {"{d}/in/rig.yaml"}, {"Add it"}));
  v.push_back(K("scenario_rig_file_focal_1e300", "--quiet --scenario {d}/in/s.yaml --out {o}",
                {Write("in/s.yaml", kScenarioBase + "rig: {file: rig.yaml}\n"),
                 Edited("in/rig.yaml", "session/rig.yaml", [](const std::string& rig) {
                   std::string out = rig;
                   const size_t k = out.find("K: [") + 4;
                   out.replace(k, out.find(',', k) - k, "1e300");
                   return out;
                 })},
                {"{d}/in/rig.yaml", "K"}));
  return v;
}

}  // namespace legtrack::bad_input
