// The scenario of a synthetic lab session (legtrack-simulate): which rig, which subject, which
// motion, which disturbances and which outputs. Plain data with a documented default on every field,
// Validate() and Problem(), the built-in presets of the paper's experiments, and the YAML reader and writer.
//
// Scenario YAML (every key optional; `preset` first fills every field, the other keys override it;
// unknown keys are errors naming file:line:column):
//
//   preset: clean                    # base scenario (ScenarioPreset names), default clean
//   name: walking_clean              # free text, written into the session
//   random_seed: 1                   # seeds everything: rig, motion variation, lab texture,
//                                    #   disturbances, markers, scan, time offsets, dropped frames
//   num_threads: 0                   # 0: all cores
//   frames: 120                      # session frames (ticks) to render, >= 1
//   duration: 0                      # seconds; > 0 overrides frames (frames = round(duration * frame_rate))
//   frame_rate: 60                   # Hz (the paper's cameras grabbed 60 fps)
//   image_size: [640, 480]           # generated rig only
//   rig:
//     file: ""                       # a rig.yaml (relative to the scenario file); empty: generate a ring
//     ring: {num_cameras: 4, radius: 3.5, height: 1.3, vertical_fov: 0.698, position_sigma: 0.02, ...}
//   subject:
//     name: subject
//     anthropometry: {height: 1.66, mass: 60, thigh_girth: 0.55, ...}   # model/anthropometry.h keys
//     mesh: {points_around: 48, pelvis_rings: 16, thigh_rings: 18, shank_rings: 18, foot_rings: 14}
//     upper_body: true                # draw trunk, head and arms
//     suit_rgb: [36, 36, 40]          # colours (0..255)
//     top_rgb: [58, 64, 82]
//     skin_rgb: [196, 150, 126]
//     arm_swing_gain: 0.8  arm_raise_gain: 7.5  arm_rest_abduction: 0.12  elbow_flexion: 0.35
//   motion:
//     source: walking                 # walking | jumping_jack | file
//     file: ""                        # angles CSV (model/motion_io.h layout) or legtrack's .mot, source: file
//     loop: false                     # source: file: repeat the recording in place (ScenarioMotionOptions)
//     start_time: 0.5                 # seconds into the motion at session frame 0
//     walking: {speed: 1.37, cadence: 113, treadmill: true, stride_time_cv: 0.02, amplitude_cv: 0.05}
//     jumping_jack: {jump_rate: 120, jump_height: 0.08, hip_abduction: 0.349, amplitude_cv: 0.05}
//     heading: 0  start_x: 0  start_y: 0
//   disturbances:                     # sim/disturbances.h; preset first, then the overrides
//     preset: clean                   # clean | noise25 | boxes50 | bars3 | dropout
//     pixel_noise: {fraction: 0.25, per_channel: false}
//     boxes: {count: 50, min_size: 0.02, max_size: 0.12, min_gray: 0, max_gray: 255}
//     bars: {count: 3, thickness: 0.06, min_row: 0.1, max_row: 0.9, min_gray: 96, max_gray: 160}
//     dropout: {cameras: ["@first"], begin_fraction: 0.75, end_fraction: 1.0}
//     motion_blur: {length_px: 0, direction: 0}
//     sensor_noise: {sigma: 2.0}
//   scene: {supersample: 3, lighting_amplitude: 0.12, lighting_period: 8}
//   timing: {time_offset_sd: 0, time_offsets: {cam2: 0.004}, drop_probability: 0,
//            dropped_frames: {cam3: [10, 11]}}
//   markers: {frame_rate: 120, static_duration: 2, soft_tissue_sd: 0.002, soft_tissue_gain_sd: 0.005,
//             noise_sd: 0.0005}
//   scan: {num_points: 40000, noise_sd: 0.001}
//   calibration: {num_views: 8, volume_half_width: 0.6, min_height: 0.4, max_height: 1.4, edge_length: 0.5,
//                 tags_per_face: 2, face_dpi: 100, samples_per_axis: 4}
//   outputs: {images: true, truth_buffers: true, markers: true, scan: true, calibration: true,
//             preview: true}
//
// Units: metres, radians, seconds, Hz. Frames: world z up, floor z = 0 (DESIGN.md).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <map>
#include <string>
#include <vector>

#include "model/anthropometry.h"
#include "model/model_generator.h"
#include "model/motion.h"
#include "sim/disturbances.h"
#include "sim/rig_generator.h"

namespace legtrack {

// The built-in scenarios: the paper's experiments (section 4) and a small one for tests.
enum class ScenarioPreset {
  kClean,    // "clean": walking, no synthetic disturbance (sensor noise and lighting change only)
  kNoise25,  // "noise25": walking, 25% of the pixels replaced by uniform noise
  kBoxes50,  // "boxes50": walking, 50 random boxes per frame and 25% noise (paper figure 4)
  kBars3,    // "bars3": walking, 3 enduring gray bars and 25% noise (paper figure 5)
  kDropout,  // "dropout": walking, the person invisible to the first camera in the last quarter, 25% noise
  kJumping,  // "jumping": jumping jacks with 25% noise (the paper's generalisation test, figure 6)
  kSmall,    // "small": clean walking, 6 frames at 320x240, a coarse subject mesh: for tests
};
const char* ScenarioPresetToString(ScenarioPreset preset);
// InputError naming `where`, the text and the known presets.
ScenarioPreset StringToScenarioPreset(const std::string& name, const std::string& where = "preset");
std::vector<std::string> ScenarioPresetNames();

enum class MotionSource {
  kWalking,      // "walking": model/motion.h's normative gait
  kJumpingJack,  // "jumping_jack": model/motion.h's jumping-jack model
  kFile,         // "file": an angles CSV with the pelvis trajectory (model/motion_io.h)
};
const char* MotionSourceToString(MotionSource source);
MotionSource StringToMotionSource(const std::string& name, const std::string& where = "motion.source");

// The dropout camera name that stands for the rig's first camera (resolved when the rig is known).
inline constexpr const char* kFirstCameraPlaceholder = "@first";

// The measures of the default ground-truth subject: a 1.66 m, 60 kg adult with wider hips, fuller
// thighs and slimmer calves than the generic template (AnthropometricMeasures{}, 1.75 m, 70 kg):
// height -5.1%, hip girth +4.2%, thigh girth +5.8%, calf girth -5.4% (all segment lengths follow the
// height, so they differ by 5.1%). Every value is within the adult range of anthropometric surveys.
AnthropometricMeasures DefaultSubjectMeasures();
// The subject's mesh: finer than the template's (MeshGeneratorOptions{}): 48 points around and
// 16/18/18/14 rings (about 11,000 triangles against 4,992), so no test passes by drawing the
// tracker's own mesh.
MeshGeneratorOptions DefaultSubjectMesh();

struct SubjectOptions {
  std::string name = "subject";  // model name written into truth/subject.yaml
  AnthropometricMeasures measures = DefaultSubjectMeasures();
  MeshGeneratorOptions mesh = DefaultSubjectMesh();
  // Draw a trunk, neck, head and arms attached to the pelvis (sim/body.h). They are in the images and
  // the full-body mask, not in the leg model or the leg mask. false: legs and pelvis only.
  bool upper_body = true;
  // Albedo of the leg suit (pelvis and legs), of the shirt (trunk, arms) and of the skin (neck, head,
  // hands), 0..255 RGB. The suit is dark gray as in the paper's figure 1.
  std::array<int, 3> suit_rgb = {36, 36, 40};
  std::array<int, 3> top_rgb = {58, 64, 82};
  std::array<int, 3> skin_rgb = {196, 150, 126};
  // Arm motion derived from the leg angles (sim/body.h ArmPoseFromLegs): shoulder flexion = gain x
  // half the difference of the contralateral and ipsilateral hip flexion (arms swing opposite to the
  // legs), >= 0; shoulder abduction = rest + raise gain x the mean hip abduction (arms up in jumping
  // jacks), >= 0, capped at 2.8 rad; elbow flexion, radians, in [0, 2].
  double arm_swing_gain = 0.8;
  double arm_raise_gain = 7.5;
  double arm_rest_abduction = 0.12;
  double elbow_flexion = 0.35;
};

struct ScenarioMotionOptions {
  MotionSource source = MotionSource::kWalking;
  // Angles CSV for source kFile, relative to the scenario file's folder (or absolute).
  // A .mot must be one legtrack wrote (legtrack-convert's, model/motion_io.h ReadMotionMot).
  std::filesystem::path file;
  // source kFile only: repeat the recording to cover the session, in place, as on a treadmill. The
  // loop ends at the frame (at least 0.6 s after the first) whose joint angles over 3 frames are
  // closest to the first 3 frames'; within a loop the pelvis's horizontal displacement over the loop
  // is removed linearly (its mean velocity) and its mean horizontal position put at (start_x,
  // start_y). The terminal and the warnings say the loop's length. false (default): the file as it is.
  bool loop = false;
  // Time into the motion shown at session frame 0, seconds, >= 0. 0.5 s skips the generator's start
  // and leaves room for negative camera time offsets.
  double start_time = 0.5;
  // Generator options for kWalking / kJumpingJack. kind, sample_rate, num_cycles, body_height,
  // pelvis_height, joint_limits and random_seed are set by the simulator (from the source, the
  // session length, the subject and the scenario's random_seed); the walking and jumping-jack
  // options, heading and start position are used as given. Default: walking on a treadmill (the
  // pelvis stays over the ring centre, so the subject never leaves the cameras' views).
  MotionOptions generator = DefaultGeneratorOptions();

  static MotionOptions DefaultGeneratorOptions();
};

struct SceneOptions {
  // Supersampling of the body: samples per pixel along each axis, odd (the centre sample sits on the
  // pixel centre and gives the id buffers and masks), in [1, 7]. Edges are anti-aliased with
  // supersample^2 levels; the cost of the body render grows with its square.
  int supersample = 3;
  // Slow global lighting change: every pixel (lab and person) is multiplied by
  // 1 + lighting_amplitude * sin(2 pi t / lighting_period + phase), phase from the seed. Amplitude in
  // [0, 0.5]; period in seconds, > 0.
  double lighting_amplitude = 0.12;
  double lighting_period = 8.0;
};

struct TimingOptions {
  // Per-camera time offsets, seconds: each camera except the first draws Normal(0, sd) truncated at
  // 3 sd (seeded). 0 (default): genlocked cameras, as in the paper. >= 0, below half a frame keeps
  // frames matched to the nearest tick.
  double time_offset_sd = 0.0;
  // Explicit offsets by camera name (seconds); they override the drawn ones.
  std::map<std::string, double> time_offsets;
  // Probability that a camera drops a frame, per camera and frame, in [0, 0.5] (seeded). Dropped
  // frames have no image file and are listed in session.yaml.
  double drop_probability = 0.0;
  // Explicit dropped frames by camera name (session frame numbers), added to the drawn ones.
  std::map<std::string, std::vector<int>> dropped_frames;
};

struct SimMarkerOptions {
  // Rate of the marker system, Hz, > 0 (the paper's Motion Analysis Falcon cameras: 60-240 Hz).
  double frame_rate = 120.0;
  // Length of the static trial (standing pose), seconds, > 0.
  double static_duration = 2.0;
  // Soft-tissue artefact (sim/markers.h): standard deviation of the smooth random offset per axis,
  // metres, and of each angle-coupling coefficient (metres per radian of an adjacent joint), >= 0.
  double soft_tissue_sd = 0.002;
  double soft_tissue_gain_sd = 0.005;
  // White measurement noise of the marker system per coordinate, metres, >= 0.
  double noise_sd = 0.0005;
};

struct ScanOptions {
  // Points of the simulated surface scan of the subject standing (zero pose), >= 100.
  int num_points = 40000;
  // Gaussian noise per coordinate, metres, >= 0 (structured-light body scanners: about 1 mm).
  double noise_sd = 0.001;
};

struct CalibrationViewOptions {
  // Cube poses through the capture volume; the last one lies on the floor (floor frame). >= 1.
  int num_views = 8;
  // Where the cube's centre goes in the other views: within volume_half_width (m, in [0, 3]) of the
  // ring centre along x and y, at heights in [min_height, max_height] (m, 0 <= min <= max <= 3).
  // The defaults, 0.6 m and 0.4-1.4 m, are a person carrying the cube through the middle of the
  // volume: it then covers about a third of each image at the ring's default field of view, and the
  // lens distortion near the image borders is an extrapolation (calib/rig_compare.h). A larger
  // volume reaches the image borders.
  double volume_half_width = 0.6;
  double min_height = 0.4;
  double max_height = 1.4;
  // The cube (calib/target_generator.h): edge length (m, > 0), tags per face side (>= 1).
  double edge_length = 0.5;
  int tags_per_face = 2;
  // Resolution of the printed face images written beside the cube YAML, dots per inch, > 0.
  double face_dpi = 100.0;
  // Sub-samples per pixel axis of the cube views (render/textured_scene.h, N x N per pixel), in
  // [1, 16]. The renderer integrates the print exactly over every sub-sample's footprint, so the
  // tags' edges are exact at any N; N only anti-aliases the cube's outline against the lab and the
  // floor. The ray table costs 32 + 8 N^2 bytes and one undistortion per sub-sample per pixel.
  int samples_per_axis = 4;
};

struct OutputOptions {
  bool images = true;         // <camera>/<frame>.png (with disturbances)
  bool truth_buffers = true;  // truth/<camera>/ masks and id buffers
  bool markers = true;        // markers/static.trc and markers/motion.trc
  bool scan = true;           // truth/scan.ply
  bool calibration = true;    // calibration/ cube target, face images and cube poses
  bool preview = true;        // preview.png (contact sheet of one frame)
};

// The largest session simulated: frames, and seconds of session time (the generated motion behind
// it is sampled at 240 Hz; model/motion.h kMaxGeneratedFrames).
inline constexpr int kMaxSessionFrames = 100000;
inline constexpr double kMaxSessionSeconds = 1200.0;

struct ScenarioOptions {
  std::string name = "clean";
  // Seed of every random draw of the session (see the file comment). Same seed and options:
  // byte-identical session files, whatever num_threads.
  std::uint64_t random_seed = 1;
  // Worker threads for rendering (frames x cameras in parallel). 0: core/parallel.h DefaultThreadCount()
  // (LEGTRACK_THREADS, else every core).
  // Results do not depend on it. >= 0.
  int num_threads = 0;
  // Session frames (ticks), in [1, kMaxSessionFrames], at frame_rate Hz (> 0), lasting at most
  // kMaxSessionSeconds.
  int num_frames = 120;
  double frame_rate = 60.0;

  // Rig: a rig.yaml (absolute, or relative to the scenario file's folder; resolved on reading) or,
  // when empty, the generated ring (its random_seed is replaced by the scenario's).
  std::filesystem::path rig_file;
  RingRigOptions ring;

  SubjectOptions subject;
  ScenarioMotionOptions motion;
  // The disturbance preset the options started from (informative; `disturbances` is what applies).
  DisturbancePreset disturbance_preset = DisturbancePreset::kClean;
  // Resolved disturbances; dropout camera kFirstCameraPlaceholder stands for the rig's first camera.
  // Their random_seed is replaced by the scenario's.
  DisturbanceOptions disturbances = DefaultDisturbances(DisturbancePreset::kClean);
  SceneOptions scene;
  TimingOptions timing;
  SimMarkerOptions markers;
  ScanOptions scan;
  CalibrationViewOptions calibration;
  OutputOptions outputs;

  // Throws InputError (prefixed by `where`) with Problem()'s message on bad options.
  void Validate(const std::string& where) const;
  // Empty when usable, else "scenario option '<field>' = <value>: <rule>" for the first bad field
  // (disturbances: DisturbanceOptions::Problem's message). The reader places it at the field's line.
  std::string Problem() const;
  // The preset's disturbances plus the simulator's physical defaults (sensor noise sigma 2).
  static DisturbanceOptions DefaultDisturbances(DisturbancePreset preset);
};

// The built-in scenario of a preset (see ScenarioPreset).
ScenarioOptions ScenarioForPreset(ScenarioPreset preset);

// Reads a scenario YAML (layout in the file comment). InputError naming file:line:column and the key
// for a syntax error, an unknown key, a wrong type, an unknown preset or source, and every rule of
// Problem() (e.g. "disturbances.pixel_noise.fraction = 1.5: allowed range [0, 1]" at its line).
// Relative paths are resolved against the file's folder.
ScenarioOptions ReadScenario(const std::filesystem::path& path);
// The same from text; `name` stands for the file in messages, `base_dir` resolves relative paths.
ScenarioOptions ParseScenario(const std::string& text, const std::string& name,
                              const std::filesystem::path& base_dir = {});
// The plain-valued sections of a scenario as declared fields (core/option_fields.h), in the order
// ScenarioToYaml writes them (the subject's measures and mesh, the walking and jumping jack: their
// lists are beside them in model/).
class OptionVisitor;
void VisitFields(RingRigOptions& options, OptionVisitor& visit);
void VisitFields(PixelNoiseOptions& options, OptionVisitor& visit);
void VisitFields(BoxOcclusionOptions& options, OptionVisitor& visit);
void VisitFields(BarOcclusionOptions& options, OptionVisitor& visit);
void VisitFields(DropoutOptions& options, OptionVisitor& visit);
void VisitFields(MotionBlurOptions& options, OptionVisitor& visit);
void VisitFields(SensorNoiseOptions& options, OptionVisitor& visit);
void VisitFields(SceneOptions& options, OptionVisitor& visit);
void VisitFields(SimMarkerOptions& options, OptionVisitor& visit);
void VisitFields(ScanOptions& options, OptionVisitor& visit);
void VisitFields(CalibrationViewOptions& options, OptionVisitor& visit);
void VisitFields(OutputOptions& options, OptionVisitor& visit);

// Overrides of a scenario given on a command line. Unset fields leave the scenario alone.
struct ScenarioOverrides {
  std::optional<int> num_frames;   // frames, in [1, kMaxSessionFrames]
  std::string image_size;          // "WxH", e.g. "640x480": the generated ring's image size
  bool has_seed = false;           // random_seed given
  std::uint64_t random_seed = 0;
  std::optional<int> num_threads;  // num_threads, in [0, 1024]
};
// Applies the overrides and validates the result. InputError naming the override by its
// command-line name for a value out of range (0 frames included), and an image size with a rig file.
void ApplyOverrides(const ScenarioOverrides& overrides, ScenarioOptions* scenario);

// The resolved scenario as YAML (every field, in the layout above; no preset key: it is resolved),
// with `program: legtrack <version>`. ParseScenario of it gives back the same options.
std::string ScenarioToYaml(const ScenarioOptions& scenario);

}  // namespace legtrack
