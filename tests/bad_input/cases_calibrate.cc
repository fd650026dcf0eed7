// legtrack-calibrate on bad input: images that are not images, targets and rigs with impossible
// values, options out of range, requests too large to make.
#include <map>

#include "tests/bad_input/cases.h"

namespace legtrack::bad_input {
namespace {

const char* kTool = "legtrack-calibrate";
const std::string kCalibrate = "--quiet --target {d}/in/target.yaml --images {d}/in/images --out {o}/rig.yaml";
const std::string kFromDetections = "--quiet --target {d}/in/target.yaml --detections {d}/in/det --out {o}/rig.yaml";
const std::string kDetect = "detect --quiet --target {d}/in/target.yaml --images {d}/in/images --out {o}";
const std::string kCompare = "compare --quiet {d}/in/reference.yaml {d}/in/rig.yaml --out {o}/compare.yaml";

std::vector<Step> CalIn() { return {Copy("in/target.yaml", "session/calibration/cube.yaml"), Images("in/images")}; }
std::vector<Step> DetIn() {
  return {Copy("in/target.yaml", "session/calibration/cube.yaml"), Copy("in/det", "cal/rig_detections")};
}
std::vector<Step> RigsIn() { return {Copy("in/reference.yaml", "session/rig.yaml"), Copy("in/rig.yaml", "cal/rig.yaml")}; }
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

}  // namespace

std::vector<Case> CalibrateCases() {
  std::vector<Case> v;
  const std::string jpg = "{d}/in/images/cam1/view_010.jpg";
  // Issue 16: a .jpg that is not a JPEG aborted the tag library's decoder (exit 134).
  v.push_back(K("jpg_that_is_not_a_jpeg", kCalibrate,
                With(CalIn(), {Write("in/images/cam1/view_010.jpg", "this is not a JPEG\n")}), {jpg}));
  v.push_back(K("jpg_that_is_not_a_jpeg_detect", kDetect,
                With(CalIn(), {Write("in/images/cam1/view_010.jpg", "this is not a JPEG\n")}), {jpg}));
  v.push_back(K("jpg_that_is_not_a_jpeg_opencv_decoder", kCalibrate + " --jpeg-decoder opencv",
                With(CalIn(), {Write("in/images/cam1/view_010.jpg", "this is not a JPEG\n")}), {jpg}));
  v.push_back(K("jpg_that_is_empty", kCalibrate, With(CalIn(), {Write("in/images/cam1/view_010.jpg", "")}), {jpg}));
  // A PNG named .jpg is read by its content (no error).
  Case png_named_jpg = K("jpg_that_holds_a_png_is_read_by_its_content", kDetect,
                         With(CalIn(), {Copy("in/images/cam1/view_010.jpg", "session/calibration/cam1/view_000.png")}),
                         {});
  png_named_jpg.exit = 0;
  v.push_back(png_named_jpg);
  v.push_back(K("jpg_garbage_after_a_jpeg_signature", kCalibrate,
                With(CalIn(), {Write("in/images/cam1/view_010.jpg", std::string("\xff\xd8\xff\xe0", 4) + Garbage(2000))}),
                {jpg}));
  // A camera whose only image is a truncated JPEG (shared data: a real one, cut).
  v.push_back(K("jpg_truncated", kCalibrate,
                With(CalIn(), {CopyShared("in/images/cam5/view_000.jpg", "calib/opencv_chessboard_stereo/left01.jpg",
                                          Truncate(0.3))}),
                {"{d}/in/images/cam5/view_000.jpg"}));
  v.push_back(K("png_that_is_text", kCalibrate,
                With(CalIn(), {Write("in/images/cam3/view_001.png", "not an image\n")}), {"{d}/in/images/cam3/view_001.png"}));
  v.push_back(K("png_of_another_size_in_a_camera", kCalibrate,
                With(CalIn(), {Copy("in/images/cam2/view_003.png", "targets/board_front.png")}),
                {"{d}/in/images/cam2/view_003.png"}));
  // Issue 16: the same camera folder twice (a copy, a symlink) was calibrated as two cameras.
  v.push_back(K("same_camera_folder_twice_as_a_copy", kCalibrate,
                With(CalIn(), {Copy("in/images/cam5", "session/calibration/cam1")}), {"cam1", "cam5"}));
  v.push_back(K("same_camera_folder_twice_as_a_symlink", kCalibrate,
                With(CalIn(), {Symlink("in/images/cam5", "{d}/in/images/cam1")}), {"cam1", "cam5"}));
  v.push_back(K("images_folder_without_camera_folders", kCalibrate,
                {Copy("in/target.yaml", "session/calibration/cube.yaml"),
                 Copy("in/images/view_000.png", "session/calibration/cam1/view_000.png"),
                 Copy("in/images/view_001.png", "session/calibration/cam1/view_001.png")},
                {"{d}/in/images"}));
  v.push_back(K("images_folder_missing", kCalibrate, {Copy("in/target.yaml", "session/calibration/cube.yaml")},
                {"{d}/in/images"}));
  v.push_back(K("images_folder_is_a_file", kCalibrate,
                {Copy("in/target.yaml", "session/calibration/cube.yaml"), Write("in/images", "x\n")}, {"{d}/in/images"}));
  // A camera folder without images is skipped with a warning naming it (not an error).
  Case empty_camera = K("camera_folder_without_images_is_skipped_with_a_warning", kCalibrate,
                        With(CalIn(), {MakeDir("in/images/cam5")}), {"warning: ", "{d}/in/images/cam5"});
  empty_camera.exit = 0;
  v.push_back(empty_camera);
  v.push_back(K("no_target_option", "--quiet --images {d}/in/images --out {o}/rig.yaml", CalIn(), {"--target"}));
  v.push_back(K("no_out_option", "--quiet --target {d}/in/target.yaml --images {d}/in/images", CalIn(), {"--out"}));
  v.push_back(K("neither_images_nor_detections", "--quiet --target {d}/in/target.yaml --out {o}/rig.yaml", CalIn(),
                {"--images"}));
  v.push_back(K("unknown_option", kCalibrate + " --decimate 2", CalIn(), {"--decimate"}));
  // Options out of range: named before anything is detected or written.
  const std::pair<const char*, const char*> bad_options[] = {
      {"decimation_below_1", "--decimation 0.5"},       {"decimation_zero", "--decimation 0"},
      {"max_hamming_3", "--max-hamming 3"},             {"max_hamming_negative", "--max-hamming -1"},
      {"refinement_unknown", "--refinement subpixel"},  {"jpeg_decoder_unknown", "--jpeg-decoder libjpeg"},
      {"chessboard_method_unknown", "--chessboard-method fast"}, {"huber_px_zero", "--huber-px 0"},
      {"huber_px_negative", "--huber-px -1"},           {"outlier_sigmas_zero", "--outlier-sigmas 0"},
      {"max_iterations_zero", "--max-iterations 0"},    {"max_iterations_negative", "--max-iterations -5"},
      {"num_threads_negative", "--num-threads -1"},     {"frame_rate_negative", "--frame-rate -30"},
      {"frame_rate_nan", "--frame-rate nan"},           {"min_coverage_warning_above_1", "--min-coverage-warning 2"},
      {"extrapolation_ratio_zero", "--extrapolation-ratio 0"}, {"extrapolation_px_negative", "--extrapolation-px -1"},
      {"blur_huge", "--blur 1e9"},                      {"subpix_half_window_zero", "--subpix-half-window 0"},
      {"min_charuco_corners_zero", "--min-charuco-corners 0"}, {"refine_edges_not_a_boolean", "--refine-edges maybe"},
  };
  // The message may name the option or the field it sets (--huber-px: huber_scale_px).
  const std::map<std::string, std::string> field_of = {{"--huber-px", "--huber-px OR huber_scale_px"},
                                                       {"--extrapolation-ratio", "extrapolation_ratio"},
                                                       {"--subpix-half-window", "subpix_half_window"},
                                                       {"--min-charuco-corners", "min_charuco_corners"}};
  for (const auto& [name, option] : bad_options) {
    const std::string flag = std::string(option).substr(0, std::string(option).find(' '));
    const auto field = field_of.find(flag);
    v.push_back(K(std::string("option_") + name, kCalibrate + " " + option, CalIn(),
                  {field != field_of.end() ? field->second : OptionNamed(flag)}));
  }
  v.push_back(K("detect_decimation_below_1", kDetect + " --decimation 0.5", CalIn(), {OptionNamed("--decimation")}));
  v.push_back(K("floor_frame_unknown", kFromDetections + " --floor-frame view_999", DetIn(), {"view_999"}));
  v.push_back(K("reference_camera_unknown", kFromDetections + " --reference-camera cam9", DetIn(), {"cam9"}));
  // Fixed intrinsics that do not fit.
  v.push_back(K("fixed_intrinsics_of_other_cameras", kFromDetections + " --fixed-intrinsics {d}/in/fixed.yaml",
                With(DetIn(), {Edited("in/fixed.yaml", "cal/rig.yaml", ReplaceAll("name: cam", "name: other"))}),
                {"{d}/in/fixed.yaml"}));
  v.push_back(K("fixed_intrinsics_of_another_image_size", kFromDetections + " --fixed-intrinsics {d}/in/fixed.yaml",
                With(DetIn(), {Edited("in/fixed.yaml", "cal/rig.yaml", ReplaceAll("[320, 240]", "[640, 480]"))}),
                {"--fixed-intrinsics", "image size"}));
  v.push_back(K("fixed_intrinsics_focal_negative", kFromDetections + " --fixed-intrinsics {d}/in/fixed.yaml",
                With(DetIn(), {Edited("in/fixed.yaml", "cal/rig.yaml", ReplaceFirst("K: [", "K: [-"))}),
                {"{d}/in/fixed.yaml"}));
  // Targets that cannot be.
  const std::string target = "{d}/in/target.yaml";
  auto target_edit = [&](const std::string& name, Edit edit, std::vector<std::string> expect) {
    expect = Prepend(target, expect);
    v.push_back(K("target_" + name, kFromDetections,
                  {Edited("in/target.yaml", "session/calibration/cube.yaml", edit), Copy("in/det", "cal/rig_detections")},
                  expect));
  };
  target_edit("duplicate_tag_id", ReplaceFirst("- id: 1\n", "- id: 0\n"), {"0"});
  target_edit("tag_with_three_corners", ReplaceFirst("corners: [[0.25, -0.225, 0.024999999999999994], ",
                                                     "corners: ["), {});
  target_edit("corner_not_a_number", ReplaceFirst("[0.25, -0.225, 0.024999999999999994]", "[0.25, abc, 0.025]"), {});
  target_edit("corner_nan", ReplaceFirst("[0.25, -0.225, 0.024999999999999994]", "[0.25, .nan, 0.025]"), {});
  target_edit("corner_1e300", ReplaceFirst("[0.25, -0.225, 0.024999999999999994]", "[0.25, 1e300, 0.025]"), {});
  target_edit("no_tags", [](const std::string& t) { return t.substr(0, t.find("tags:")) + "tags: []\n"; }, {"tags"});
  target_edit("family_unknown", ReplaceFirst("family: tag36h11", "family: tag99h99"), {"tag99h99"});
  target_edit("kind_unknown", ReplaceFirst("kind: cube", "kind: sphere"), {"sphere"});
  target_edit("tag_id_beyond_the_family", ReplaceFirst("- id: 0\n", "- id: 5000\n"), {"5000"});
  target_edit("degenerate_tag", ReplaceFirst("[0.25, -0.024999999999999994, 0.024999999999999994], [0.25, -0.024999999999999994, 0.225]",
                                             "[0.25, -0.225, 0.024999999999999994], [0.25, -0.225, 0.024999999999999994]"),
              {});
  // Detections that do not fit the target.
  v.push_back(K("detections_of_another_family", kFromDetections,
                {Copy("in/target.yaml", "session/calibration/cube.yaml"), Copy("in/det", "cal/rig_detections"),
                 Change("in/det/detections.yaml", ReplaceFirst("family: tag36h11", "family: tag25h9"))},
                {"{d}/in/det", "family"}));
  v.push_back(K("detections_folder_empty", kFromDetections,
                {Copy("in/target.yaml", "session/calibration/cube.yaml"), MakeDir("in/det")}, {"{d}/in/det"}));
  v.push_back(K("detections_folder_missing", kFromDetections, {Copy("in/target.yaml", "session/calibration/cube.yaml")},
                {"{d}/in/det"}));
  v.push_back(K("detections_corner_nan", kFromDetections,
                {Copy("in/target.yaml", "session/calibration/cube.yaml"), Copy("in/det", "cal/rig_detections"),
                 Change("in/det/detections.yaml", ReplaceFirst("corners: [[", "corners: [[.nan, "))},
                {"{d}/in/det"}));
  // make-target: sizes out of range, requests too large to make (issue 16: --dpi 3000 ran past a
  // minute at 3.3 GB; --dpi 1e6 ended in std::bad_alloc).
  auto target_option = [&](const std::string& name, const std::string& kind, const std::string& option,
                           std::vector<std::string> expect, double timeout = 30) {
    for (auto& e : expect) {
      if (e.rfind("--", 0) == 0) e = OptionNamed(e);
    }
    Case c = K("make_target_" + kind + "_" + name, "make-target " + kind + " --quiet " + option + " --out {o}/t.yaml", {},
               expect);
    c.timeout = timeout;
    v.push_back(c);
  };
  target_option("dpi_3000", "cube", "--dpi 3000", {"--dpi"}, 20);
  target_option("dpi_1e6", "cube", "--dpi 1e6", {"--dpi"}, 20);
  target_option("dpi_zero", "cube", "--dpi 0", {"--dpi"});
  target_option("dpi_negative", "cube", "--dpi -300", {"--dpi"});
  target_option("dpi_nan", "cube", "--dpi nan", {"--dpi"});
  target_option("edge_zero", "cube", "--edge 0", {"--edge"});
  target_option("edge_negative", "cube", "--edge -0.5", {"--edge"});
  target_option("edge_1000_m", "cube", "--edge 1000", {"--edge"}, 20);
  target_option("tags_per_face_zero", "cube", "--tags-per-face 0", {"--tags-per-face"});
  target_option("tags_per_face_1000", "cube", "--tags-per-face 1000", {"--tags-per-face", "margin"}, 20);
  target_option("margin_wider_than_a_cell", "cube", "--margin 0.3", {"--margin"});
  target_option("margin_negative", "cube", "--margin -0.01", {"--margin"});
  target_option("family_unknown", "cube", "--family tag99h99", {"tag99h99"});
  target_option("first_id_negative", "cube", "--first-id -1", {"--first-id"});
  target_option("first_id_beyond_the_family", "cube", "--first-id 580", {"--first-id"});
  target_option("rows_zero", "board", "--rows 0", {"--rows"});
  target_option("cols_negative", "board", "--cols -2", {"--cols"});
  target_option("tag_size_zero", "board", "--tag-size 0", {"--tag-size"});
  target_option("spacing_negative", "board", "--spacing -0.01", {"--spacing"});
  target_option("dpi_1e6", "board", "--dpi 1e6", {"--dpi"}, 20);
  target_option("spacing_ratio_negative", "aprilgrid", "--spacing-ratio -1", {"--spacing-ratio"});
  target_option("rows_too_many_for_the_family", "aprilgrid", "--rows 100 --cols 100", {"fewer tags OR --rows"}, 20);
  target_option("inner_corners_1", "chessboard", "--inner-corners-x 1", {"--inner-corners-x"});
  target_option("square_size_zero", "chessboard", "--square-size 0", {"--square-size"});
  target_option("dpi_1e9", "chessboard", "--dpi 1e9", {"--dpi"}, 20);
  target_option("marker_larger_than_its_square", "charuco", "--marker-size 0.05", {"--marker-size"});
  target_option("dictionary_unknown", "charuco", "--dictionary DICT_9X9_1", {"DICT_9X9_1"});
  target_option("squares_1", "charuco", "--squares-x 1", {"squares"});
  target_option("too_many_squares_for_the_dictionary", "charuco", "--squares-x 40 --squares-y 40 --dictionary DICT_4X4_50",
                {"DICT_4X4_50"});
  v.push_back(K("make_target_kind_unknown", "make-target sphere --out {o}/t.yaml", {}, {"sphere OR cube, board"}));
  // compare: rigs with impossible values (issue 16: focal length 1e300 was compared without complaint).
  auto rig_edit = [&](const std::string& name, Edit edit, std::vector<std::string> expect) {
    expect = Prepend("{d}/in/rig.yaml", expect);
    v.push_back(K("compare_rig_" + name, kCompare,
                  {Copy("in/reference.yaml", "session/rig.yaml"), Edited("in/rig.yaml", "cal/rig.yaml", edit)}, expect));
  };
  const auto focal = [](const std::string& value) {
    return [value](const std::string& rig) {
      std::string out = rig;
      const size_t k = out.find("K: [") + 4;
      out.replace(k, out.find(',', k) - k, value);
      return out;
    };
  };
  rig_edit("focal_1e300", focal("1e300"), {"K"});
  rig_edit("focal_negative", focal("-330"), {"K"});
  rig_edit("focal_zero", focal("0"), {"K"});
  rig_edit("focal_nan", focal(".nan"), {"K"});
  rig_edit("no_common_camera", ReplaceAll("name: cam", "name: other"), {"camera"});
  rig_edit("image_size_zero", ReplaceFirst("image_size: [320, 240]", "image_size: [0, 0]"), {"image_size"});
  rig_edit("rotation_not_a_rotation", [](const std::string& rig) {
    std::string out = rig;
    const size_t r = out.find("R: [") + 4;
    out.replace(r, out.find(']', r) - r, "1, 2, 3, 4, 5, 6, 7, 8, 9");
    return out;
  }, {"R"});
  rig_edit("distortion_of_three_values", [](const std::string& rig) {
    std::string out = rig;
    const size_t r = out.find("dist: [") + 7;
    out.replace(r, out.find(']', r) - r, "0.1, 0.2, 0.3");
    return out;
  }, {"dist"});
  rig_edit("no_cameras", [](const std::string&) { return std::string("cameras: []\n"); }, {"cameras"});
  v.push_back(K("compare_detections_missing", kCompare + " --detections {d}/in/det", RigsIn(), {"{d}/in/det"}));
  v.push_back(K("compare_reference_missing", kCompare, {Copy("in/rig.yaml", "cal/rig.yaml")}, {"{d}/in/reference.yaml"}));
  v.push_back(K("compare_one_rig_only", "compare --quiet {d}/in/rig.yaml", RigsIn(), {"rig"}));
  return v;
}

}  // namespace legtrack::bad_input
