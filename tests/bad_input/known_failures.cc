// The cases of the bad-input suite that fail on today's code, grouped by the defect behind them
// (tool, input, what it does instead). They are not disabled: each still fails, with its defect in
// front of its report. Remove a case when its defect is fixed (a listed case that passes fails, so
// that the list stays true).
#include <vector>

#include "tests/bad_input/harness.h"

namespace legtrack::bad_input {
namespace {

struct Defect {
  const char* what;
  std::vector<const char*> cases;  // test names as ctest shows them
};

const Defect kDefects[] = {
    {"calibrate, detect (fix-calib): the detection cache (<rig>_detections/cache/<camera>/<image>.yaml, "
     "detect's <out>/cache) is written as each image is detected, before every input is checked, so a "
     "run that then fails (an image that is not an image, cut short, of another size; a camera folder "
     "given twice; a second output that is a folder; a full disk) leaves it under the output, exit 2 "
     "(README: nothing is written on an error)",
     {"All/CorruptInput.FailsCleanly/calibrate_detect_view_004_png_empty",
      "All/CorruptInput.FailsCleanly/calibrate_detect_view_004_png_garbage",
      "All/CorruptInput.FailsCleanly/calibrate_detect_view_004_png_truncated",
      "All/CorruptInput.FailsCleanly/calibrate_images_view_004_png_empty",
      "All/CorruptInput.FailsCleanly/calibrate_images_view_004_png_garbage",
      "All/CorruptInput.FailsCleanly/calibrate_images_view_004_png_truncated",
      "All/OutputLocation.FailsCleanly/calibrate_images_second_output_is_a_folder",
      "All/SmallDisk.FailsCleanly/calibrate_detect_fills_midway",
      "All/SmallDisk.FailsCleanly/calibrate_images_fills_midway",
      "Calibrate/BadInput.FailsCleanly/jpg_garbage_after_a_jpeg_signature",
      "Calibrate/BadInput.FailsCleanly/jpg_that_is_empty",
      "Calibrate/BadInput.FailsCleanly/jpg_that_is_not_a_jpeg",
      "Calibrate/BadInput.FailsCleanly/jpg_that_is_not_a_jpeg_detect",
      "Calibrate/BadInput.FailsCleanly/jpg_that_is_not_a_jpeg_opencv_decoder",
      "Calibrate/BadInput.FailsCleanly/jpg_truncated",
      "Calibrate/BadInput.FailsCleanly/png_of_another_size_in_a_camera",
      "Calibrate/BadInput.FailsCleanly/png_that_is_text",
      "Calibrate/BadInput.FailsCleanly/same_camera_folder_twice_as_a_copy"}},
    {"calibrate (fix-calib): --blur -1 is accepted (exit 0); the other detector options are "
     "range-checked",
     {"Calibrate/BadInput.FailsCleanly/option_blur_negative"}},
    {"calibrate make-target cube --edge 1000 (fix-calib): the message blames the margin (\"0.025 m is "
     "narrower than the family's quiet zone (62.49 m). Increase the margin\"), not the edge",
     {"Calibrate/BadInput.FailsCleanly/make_target_cube_edge_1000_m"}},
    {"calibrate, compare (fix-calib): a target or rig YAML given as detections.yaml gets \"missing key "
     "'format'. Add it\", not \"this is a target/rig file, not detections\"",
     {"All/CorruptInput.FailsCleanly/calibrate_compare_detections_detections_yaml_is_a_rig_file",
      "All/CorruptInput.FailsCleanly/calibrate_compare_detections_detections_yaml_is_a_target_file",
      "All/CorruptInput.FailsCleanly/calibrate_detections_detections_yaml_is_a_rig_file",
      "All/CorruptInput.FailsCleanly/calibrate_detections_detections_yaml_is_a_target_file"}},
    {"convert (fix-convert; not in the issue): a TRC whose DataRate (30, 1e9) contradicts its time "
     "column (rows 1/120 s apart) is accepted, exit 0 (the shared ds_std_walking2_markers.trc, OpenSim's own "
     "downsampled file, has DataRate 250 and rows 0.04 s apart: rejecting needs a decision)",
     {"Convert/BadInput.FailsCleanly/trc_data_rate_1e9",
      "Convert/BadInput.FailsCleanly/trc_data_rate_not_the_times"}},
    {"model measured (fix-tools): segment measures impossible for the height are accepted (exit 0): "
     "--thigh-length 2, --foot-length 1, --hip-width 2, --ankle-height 0.9 on a 1.7 m subject",
     {"Model/BadInput.FailsCleanly/measured_ankle_height_above_the_knee",
      "Model/BadInput.FailsCleanly/measured_foot_length_1_m",
      "Model/BadInput.FailsCleanly/measured_hip_width_wider_than_tall",
      "Model/BadInput.FailsCleanly/measured_thigh_length_longer_than_the_body"}},
    {"core (AtomicFileWriter): the hidden temporary .<name>.tmp.<pid>.<n> of a killed run is never "
     "removed: the next run at the same place succeeds and leaves it beside the fresh outputs",
     {"All/KilledRun.LeavesNothingARerunTrusts/convert",
      "All/KilledRun.LeavesNothingARerunTrusts/make_target_cube",
      "All/KilledRunLeftovers.AreNotKeptByTheNextRun/calibrate_rig",
      "All/KilledRunLeftovers.AreNotKeptByTheNextRun/convert_mot",
      "All/KilledRunLeftovers.AreNotKeptByTheNextRun/make_target_cube_face",
      "All/KilledRunLeftovers.AreNotKeptByTheNextRun/model_generic_mesh",
      "All/KilledRunLeftovers.AreNotKeptByTheNextRun/prior_build_samples",
      "All/KilledRunLeftovers.AreNotKeptByTheNextRun/prior_sample"}},
};

}  // namespace

const std::map<std::string, std::string>& KnownFailures() {
  static const std::map<std::string, std::string> known = [] {
    std::map<std::string, std::string> m;
    for (const Defect& d : kDefects) {
      for (const char* c : d.cases) m[c] = d.what;
    }
    return m;
  }();
  return known;
}

}  // namespace legtrack::bad_input
