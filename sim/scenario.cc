#include "sim/scenario.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <map>
#include <optional>
#include <set>

#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/text.h"
#include "core/option_fields.h"
#include "core/option_yaml.h"
#include "core/yaml_io.h"
#include "core/yaml_kind.h"

namespace legtrack {
namespace {

constexpr EnumName<ScenarioPreset> kScenarioPresetNames[] = {
    {ScenarioPreset::kClean, "clean"},     {ScenarioPreset::kNoise25, "noise25"}, {ScenarioPreset::kBoxes50, "boxes50"},
    {ScenarioPreset::kBars3, "bars3"},     {ScenarioPreset::kDropout, "dropout"}, {ScenarioPreset::kJumping, "jumping"},
    {ScenarioPreset::kSmall, "small"},
};
constexpr EnumName<MotionSource> kMotionSourceNames[] = {
    {MotionSource::kWalking, "walking"},
    {MotionSource::kJumpingJack, "jumping_jack"},
    {MotionSource::kFile, "file"},
};

std::string Bad(const std::string& field, const std::string& value, const std::string& rule) {
  return "scenario option '" + field + "' = " + value + ": " + rule;
}
std::string Bad(const std::string& field, double value, const std::string& rule) {
  return Bad(field, FormatDouble(value), rule);
}
// Whole numbers in full (FormatDouble would write 2000000000 as 2e+09).
std::string Bad(const std::string& field, int value, const std::string& rule) {
  return Bad(field, std::to_string(value), rule);
}
bool Finite(double v) { return std::isfinite(v); }
// The message of a model options struct's Validate(where) (it throws), "" when valid: Problem()
// reports its problems as text.
template <typename Options>
std::string ProblemOf(const Options& options, const std::string& where) {
  try {
    options.Validate(where);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// ---- reading helpers --------------------------------------------------------------------------

template <typename T>
void Read(const YamlMap& map, const char* key, T* value) {
  if (map.Has(key)) *value = map.Get<T>(key);
}
void Read(const YamlMap& map, const char* key, std::array<int, 3>* rgb) {
  if (!map.Has(key)) return;
  const std::vector<int> v = map.Get<std::vector<int>>(key);
  if (v.size() != 3) map.Fail(key, "expected three values [r, g, b]");
  for (int i = 0; i < 3; ++i) (*rgb)[i] = v[i];
}
void ReadSeed(const YamlMap& map, const char* key, std::uint64_t* seed) {
  if (!map.Has(key)) return;
  const double v = map.Get<double>(key);
  if (!(v >= 0) || v != std::floor(v) || v > 9.007199254740992e15) {
    map.Fail(key, "random_seed must be a whole number in [0, 2^53], got " + FormatDouble(v));
  }
  *seed = static_cast<std::uint64_t>(v);
}

// ---- writing helpers --------------------------------------------------------------------------

void Put(YAML::Emitter& out, const char* key, double value) { out << YAML::Key << key << YAML::Value << YamlNumber(value); }
void PutInt(YAML::Emitter& out, const char* key, long long value) { out << YAML::Key << key << YAML::Value << value; }
void PutBool(YAML::Emitter& out, const char* key, bool value) { out << YAML::Key << key << YAML::Value << value; }
void PutString(YAML::Emitter& out, const char* key, const std::string& value) {
  out << YAML::Key << key << YAML::Value << YAML::DoubleQuoted << value;
}
void PutRgb(YAML::Emitter& out, const char* key, const std::array<int, 3>& rgb) {
  out << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq << rgb[0] << rgb[1] << rgb[2] << YAML::EndSeq;
}

}  // namespace

// ---- sections of plain fields -------------------------------------------------------------------
// The keys and members of the options structs whose fields are all plain values, in the order
// ScenarioToYaml writes them (core/option_fields.h): one list serves ReadSection and WriteSection.

void VisitFields(RingRigOptions& r, OptionVisitor& v) {
  v.Field({"num_cameras"}, &r.num_cameras);
  v.Field({"radius"}, &r.radius);
  v.Field({"height"}, &r.height);
  v.Field({"ring_centre"}, r.ring_centre.data(), 2);
  v.Field({"target"}, r.target.data(), 3);
  v.Field({"first_azimuth"}, &r.first_azimuth);
  v.Field({"vertical_fov"}, &r.vertical_fov);
  {
    Vector5d d = r.distortion.ToVector();
    v.Field({"distortion"}, d.data(), 5);
    r.distortion = Distortion::FromVector(d);
  }
  v.Field({"position_sigma"}, &r.position_sigma);
  v.Field({"angle_sigma"}, &r.angle_sigma);
  v.Field({"focal_sigma"}, &r.focal_sigma);
  v.Field({"principal_point_sigma"}, &r.principal_point_sigma);
  v.Field({"distortion_sigma"}, &r.distortion_sigma);
  v.Field({"perturbation_limit"}, &r.perturbation_limit);
  v.Field({"camera_names"}, &r.camera_names);
}
void VisitFields(PixelNoiseOptions& o, OptionVisitor& v) {
  v.Field({"fraction"}, &o.fraction);
  v.Field({"per_channel"}, &o.per_channel);
}
void VisitFields(BoxOcclusionOptions& o, OptionVisitor& v) {
  v.Field({"count"}, &o.count);
  v.Field({"min_size"}, &o.min_size);
  v.Field({"max_size"}, &o.max_size);
  v.Field({"min_gray"}, &o.min_gray);
  v.Field({"max_gray"}, &o.max_gray);
}
void VisitFields(BarOcclusionOptions& o, OptionVisitor& v) {
  v.Field({"count"}, &o.count);
  v.Field({"thickness"}, &o.thickness);
  v.Field({"min_row"}, &o.min_row);
  v.Field({"max_row"}, &o.max_row);
  v.Field({"min_gray"}, &o.min_gray);
  v.Field({"max_gray"}, &o.max_gray);
}
void VisitFields(DropoutOptions& o, OptionVisitor& v) {
  v.Field({"cameras"}, &o.cameras);
  v.Field({"begin_fraction"}, &o.begin_fraction);
  v.Field({"end_fraction"}, &o.end_fraction);
}
void VisitFields(MotionBlurOptions& o, OptionVisitor& v) {
  v.Field({"length_px"}, &o.length_px);
  v.Field({"direction"}, &o.direction);
}
void VisitFields(SensorNoiseOptions& o, OptionVisitor& v) { v.Field({"sigma"}, &o.sigma); }
void VisitFields(SceneOptions& o, OptionVisitor& v) {
  v.Field({"supersample"}, &o.supersample);
  v.Field({"lighting_amplitude"}, &o.lighting_amplitude);
  v.Field({"lighting_period"}, &o.lighting_period);
}
void VisitFields(SimMarkerOptions& o, OptionVisitor& v) {
  v.Field({"frame_rate"}, &o.frame_rate);
  v.Field({"static_duration"}, &o.static_duration);
  v.Field({"soft_tissue_sd"}, &o.soft_tissue_sd);
  v.Field({"soft_tissue_gain_sd"}, &o.soft_tissue_gain_sd);
  v.Field({"noise_sd"}, &o.noise_sd);
}
void VisitFields(ScanOptions& o, OptionVisitor& v) {
  v.Field({"num_points"}, &o.num_points);
  v.Field({"noise_sd"}, &o.noise_sd);
}
void VisitFields(CalibrationViewOptions& o, OptionVisitor& v) {
  v.Field({"num_views"}, &o.num_views);
  v.Field({"volume_half_width"}, &o.volume_half_width);
  v.Field({"min_height"}, &o.min_height);
  v.Field({"max_height"}, &o.max_height);
  v.Field({"edge_length"}, &o.edge_length);
  v.Field({"tags_per_face"}, &o.tags_per_face);
  v.Field({"face_dpi"}, &o.face_dpi);
  v.Field({"samples_per_axis"}, &o.samples_per_axis);
}
void VisitFields(OutputOptions& o, OptionVisitor& v) {
  v.Field({"images"}, &o.images);
  v.Field({"truth_buffers"}, &o.truth_buffers);
  v.Field({"markers"}, &o.markers);
  v.Field({"scan"}, &o.scan);
  v.Field({"calibration"}, &o.calibration);
  v.Field({"preview"}, &o.preview);
}

namespace {

// Reads the section `key` of `parent`, when present, into `value`: its fields, then Finish (unknown
// keys are errors). `path` is its dotted name. The section, for checks of the values read; nullopt
// when it is absent.
template <typename T>
std::optional<YamlMap> ReadSection(const YamlMap& parent, const char* key, const std::string& path,
                                   OptionSections* sections, T* value) {
  if (!parent.Has(key)) return std::nullopt;
  const YamlMap m = parent.Map(key);
  ReadOptions(m, value, sections, path);
  return m;
}

// Writes `value`'s fields as the map `key`; `flow`: on one line.
template <typename T>
void WriteSection(YAML::Emitter& out, const char* key, const T& value, bool flow = false) {
  out << YAML::Key << key << YAML::Value;
  if (flow) out << YAML::Flow;
  out << YAML::BeginMap;
  EmitOptions(out, value);
  out << YAML::EndMap;
}

}  // namespace

const char* ScenarioPresetToString(ScenarioPreset preset) { return EnumToName(kScenarioPresetNames, preset); }

std::vector<std::string> ScenarioPresetNames() {
  std::vector<std::string> names;
  for (const EnumName<ScenarioPreset>& p : kScenarioPresetNames) names.push_back(p.name);
  return names;
}

ScenarioPreset StringToScenarioPreset(const std::string& name, const std::string& where) {
  return EnumFromName(kScenarioPresetNames, name, where, "scenario preset");
}

const char* MotionSourceToString(MotionSource source) { return EnumToName(kMotionSourceNames, source); }

MotionSource StringToMotionSource(const std::string& name, const std::string& where) {
  return EnumFromName(kMotionSourceNames, name, where, "motion source");
}

AnthropometricMeasures DefaultSubjectMeasures() {
  AnthropometricMeasures m;
  m.height = 1.66;
  m.mass = 60.0;
  m.pelvis_girth = 1.00;
  m.thigh_girth = 0.55;
  m.shank_girth = 0.35;
  return m;
}

MeshGeneratorOptions DefaultSubjectMesh() {
  MeshGeneratorOptions o;
  o.points_around = 48;
  o.pelvis_rings = 16;
  o.thigh_rings = 18;
  o.shank_rings = 18;
  o.foot_rings = 14;
  return o;
}

MotionOptions ScenarioMotionOptions::DefaultGeneratorOptions() {
  MotionOptions o;
  o.walking.treadmill = true;
  o.limit_policy = JointLimitPolicy::kClamp;
  return o;
}

DisturbanceOptions ScenarioOptions::DefaultDisturbances(DisturbancePreset preset) {
  DisturbanceOptions d = DisturbancesForPreset(preset, kFirstCameraPlaceholder);
  d.sensor_noise.sigma = 2.0;
  return d;
}

void ScenarioOptions::Validate(const std::string& where) const {
  const std::string problem = Problem();
  if (!problem.empty()) ThrowInputError(where, problem, "Correct the scenario (sim/scenario.h lists its keys and ranges)");
}

std::string ScenarioOptions::Problem() const {
  if (num_threads < 0 || num_threads > 1024) return Bad("num_threads", num_threads, "must be in [0, 1024] (0: all cores)");
  if (num_frames < 1) return Bad("frames", num_frames, "must be >= 1");
  if (!(frame_rate > 0) || !Finite(frame_rate)) return Bad("frame_rate", frame_rate, "must be a finite rate > 0 Hz");
  // Sizes bounded before anything is allocated (a slip such as 2000000000 frames ended in bad_alloc).
  if (num_frames > kMaxSessionFrames) {
    return Bad("frames", num_frames,
               "at most " + std::to_string(kMaxSessionFrames) + " frames are simulated (the request is " +
                   FormatDouble(std::round(num_frames / frame_rate / 36.0) / 100) + " hours at " +
                   FormatDouble(frame_rate) + " Hz, about " +
                   std::to_string(std::llround(static_cast<double>(num_frames) * ring.num_cameras * ring.image_width *
                                               ring.image_height * 9 / 1e9)) +
                   " GB of images and truth buffers before compression with the generated rig)");
  }
  if (num_frames / frame_rate > kMaxSessionSeconds) {
    return Bad("frame_rate", frame_rate,
               "the " + std::to_string(num_frames) + " frames last " + FormatDouble(num_frames / frame_rate) +
                   " s at this rate; at most " + FormatDouble(kMaxSessionSeconds) + " s are simulated");
  }
  if (rig_file.empty()) {
    std::string e = ring.Problem();
    if (!e.empty()) {
      // "ring rig option 'radius' = ..." -> name the scenario key.
      const size_t q = e.find('\'');
      return q == std::string::npos ? e : "scenario option 'rig.ring." + e.substr(q + 1);
    }
  }
  std::string e = ProblemOf(subject.measures, "scenario option 'subject.anthropometry'");
  if (!e.empty()) return e;
  e = ProblemOf(subject.mesh, "scenario option 'subject.mesh'");
  if (!e.empty()) return e;
  for (const auto& [key, rgb] : {std::pair{"subject.suit_rgb", subject.suit_rgb}, std::pair{"subject.top_rgb", subject.top_rgb},
                                 std::pair{"subject.skin_rgb", subject.skin_rgb}}) {
    for (int c : rgb) {
      if (c < 0 || c > 255) return Bad(key, c, "every channel must be in 0..255");
    }
  }
  if (!(subject.arm_swing_gain >= 0) || !Finite(subject.arm_swing_gain))
    return Bad("subject.arm_swing_gain", subject.arm_swing_gain, "must be >= 0");
  if (!(subject.arm_raise_gain >= 0) || !Finite(subject.arm_raise_gain))
    return Bad("subject.arm_raise_gain", subject.arm_raise_gain, "must be >= 0");
  if (!(subject.arm_rest_abduction >= 0 && subject.arm_rest_abduction <= 1.5))
    return Bad("subject.arm_rest_abduction", subject.arm_rest_abduction, "must be in [0, 1.5] rad");
  if (!(subject.elbow_flexion >= 0 && subject.elbow_flexion <= 2))
    return Bad("subject.elbow_flexion", subject.elbow_flexion, "must be in [0, 2] rad");
  if (motion.source == MotionSource::kFile && motion.file.empty())
    return Bad("motion.file", "\"\"", "motion.source is 'file': name the angles CSV");
  if (!(motion.start_time >= 0) || !(motion.start_time <= kMaxSessionSeconds))
    return Bad("motion.start_time", motion.start_time, "must be in [0, " + FormatDouble(kMaxSessionSeconds) + "] s");
  e = disturbances.Problem();
  if (!e.empty()) {
    const size_t q = e.find('\'');
    return q == std::string::npos ? e : "scenario option 'disturbances." + e.substr(q + 1);
  }
  if (scene.supersample < 1 || scene.supersample > 7 || scene.supersample % 2 == 0)
    return Bad("scene.supersample", scene.supersample, "must be odd and in [1, 7]");
  if (!(scene.lighting_amplitude >= 0 && scene.lighting_amplitude <= 0.5))
    return Bad("scene.lighting_amplitude", scene.lighting_amplitude, "must be in [0, 0.5]");
  if (!(scene.lighting_period > 0) || !Finite(scene.lighting_period))
    return Bad("scene.lighting_period", scene.lighting_period, "must be > 0 s");
  if (!(timing.time_offset_sd >= 0) || !Finite(timing.time_offset_sd))
    return Bad("timing.time_offset_sd", timing.time_offset_sd, "must be >= 0 s");
  for (const auto& [camera, offset] : timing.time_offsets) {
    if (!Finite(offset)) return Bad("timing.time_offsets", offset, "camera " + camera + ": must be finite (seconds)");
  }
  if (!(timing.drop_probability >= 0 && timing.drop_probability <= 0.5))
    return Bad("timing.drop_probability", timing.drop_probability, "must be in [0, 0.5]");
  for (const auto& [camera, frames] : timing.dropped_frames) {
    for (int f : frames) {
      if (f < 0 || f >= num_frames)
        return Bad("timing.dropped_frames", f, "camera " + camera + ": frame outside 0.." + std::to_string(num_frames - 1));
    }
  }
  if (!(markers.frame_rate > 0) || !(markers.frame_rate <= 1000))
    return Bad("markers.frame_rate", markers.frame_rate, "must be in (0, 1000] Hz");
  if (!(markers.static_duration > 0) || !(markers.static_duration <= 600))
    return Bad("markers.static_duration", markers.static_duration, "must be in (0, 600] s");
  if (!(markers.soft_tissue_sd >= 0 && markers.soft_tissue_sd <= 0.05))
    return Bad("markers.soft_tissue_sd", markers.soft_tissue_sd, "must be in [0, 0.05] m");
  if (!(markers.soft_tissue_gain_sd >= 0 && markers.soft_tissue_gain_sd <= 0.05))
    return Bad("markers.soft_tissue_gain_sd", markers.soft_tissue_gain_sd, "must be in [0, 0.05] m/rad");
  if (!(markers.noise_sd >= 0 && markers.noise_sd <= 0.05))
    return Bad("markers.noise_sd", markers.noise_sd, "must be in [0, 0.05] m");
  if (scan.num_points < 100 || scan.num_points > 10000000)
    return Bad("scan.num_points", scan.num_points, "must be in [100, 10000000]");
  if (!(scan.noise_sd >= 0 && scan.noise_sd <= 0.05)) return Bad("scan.noise_sd", scan.noise_sd, "must be in [0, 0.05] m");
  if (calibration.num_views < 1 || calibration.num_views > 1000)
    return Bad("calibration.num_views", calibration.num_views, "must be in [1, 1000]");
  if (!(calibration.volume_half_width >= 0 && calibration.volume_half_width <= 3))
    return Bad("calibration.volume_half_width", calibration.volume_half_width, "must be in [0, 3] m");
  if (!(calibration.min_height >= 0 && calibration.min_height <= 3))
    return Bad("calibration.min_height", calibration.min_height, "must be in [0, 3] m");
  if (!(calibration.max_height >= calibration.min_height && calibration.max_height <= 3))
    return Bad("calibration.max_height", calibration.max_height, "must be in [calibration.min_height, 3] m");
  if (!(calibration.edge_length > 0 && calibration.edge_length <= 2))
    return Bad("calibration.edge_length", calibration.edge_length, "must be in (0, 2] m");
  if (calibration.tags_per_face < 1 || calibration.tags_per_face > 20)
    return Bad("calibration.tags_per_face", calibration.tags_per_face, "must be in [1, 20]");
  if (!(calibration.face_dpi > 0 && calibration.face_dpi <= 1200))
    return Bad("calibration.face_dpi", calibration.face_dpi, "must be in (0, 1200]");
  if (calibration.samples_per_axis < 1 || calibration.samples_per_axis > 16)
    return Bad("calibration.samples_per_axis", calibration.samples_per_axis, "must be in [1, 16]");
  return "";
}

ScenarioOptions ScenarioForPreset(ScenarioPreset preset) {
  ScenarioOptions s;
  s.name = ScenarioPresetToString(preset);
  DisturbancePreset d = DisturbancePreset::kClean;
  switch (preset) {
    case ScenarioPreset::kClean: d = DisturbancePreset::kClean; break;
    case ScenarioPreset::kNoise25: d = DisturbancePreset::kNoise25; break;
    case ScenarioPreset::kBoxes50: d = DisturbancePreset::kBoxes50; break;
    case ScenarioPreset::kBars3: d = DisturbancePreset::kBars3; break;
    case ScenarioPreset::kDropout: d = DisturbancePreset::kDropout; break;
    case ScenarioPreset::kJumping:
      d = DisturbancePreset::kNoise25;
      s.motion.source = MotionSource::kJumpingJack;
      break;
    case ScenarioPreset::kSmall:
      d = DisturbancePreset::kClean;
      s.num_frames = 6;
      s.ring.image_width = 320;
      s.ring.image_height = 240;
      s.subject.mesh.points_around = 24;
      s.subject.mesh.pelvis_rings = 8;
      s.subject.mesh.thigh_rings = 10;
      s.subject.mesh.shank_rings = 10;
      s.subject.mesh.foot_rings = 8;
      s.scan.num_points = 2000;
      s.calibration.num_views = 3;
      s.calibration.face_dpi = 40;
      s.markers.static_duration = 0.5;
      break;
  }
  s.disturbance_preset = d;
  s.disturbances = ScenarioOptions::DefaultDisturbances(d);
  return s;
}

// ---- reading ------------------------------------------------------------------------------------

ScenarioOptions ParseScenario(const std::string& text, const std::string& name, const std::filesystem::path& base_dir) {
  const YamlFile file = YamlFile::Parse(text, name);
  RejectOtherLegtrackKind(file, "a scenario file",
                          "Give a scenario YAML (sim/scenario.h; legtrack-simulate writes the one it used as scenario.yaml)");
  const YamlMap root = file.RootMap();
  OptionSections sections;
  sections.Add("", root);
  ScenarioOptions s;
  if (root.Has("preset")) s = ScenarioForPreset(StringToScenarioPreset(root.Get<std::string>("preset"), root.Where("preset")));
  Read(root, "name", &s.name);
  ReadSeed(root, "random_seed", &s.random_seed);
  Read(root, "num_threads", &s.num_threads);
  Read(root, "frames", &s.num_frames);
  Read(root, "frame_rate", &s.frame_rate);
  if (root.Has("duration")) {
    const double duration = root.Get<double>("duration");
    if (!(duration > 0) || !(duration <= kMaxSessionSeconds)) {
      root.Fail("duration", "duration must be in (0, " + FormatDouble(kMaxSessionSeconds) + "] s, got " + FormatDouble(duration));
    }
    if (!(s.frame_rate > 0)) root.Fail("frame_rate", "frame_rate must be > 0 Hz");
    s.num_frames = std::max(1, static_cast<int>(std::lround(duration * s.frame_rate)));
  }
  if (root.Has("image_size")) {
    const std::vector<int> size = root.Get<std::vector<int>>("image_size");
    if (size.size() != 2) root.Fail("image_size", "expected [width, height] in pixels");
    s.ring.image_width = size[0];
    s.ring.image_height = size[1];
  }

  if (root.Has("rig")) {
    const YamlMap rig = root.Map("rig");
    sections.Add("rig", rig);
    if (rig.Has("file")) {
      const std::filesystem::path p = rig.Get<std::string>("file");
      s.rig_file = p.empty() || p.is_absolute() ? p : base_dir / p;
    }
    ReadSection(rig, "ring", "rig.ring", &sections, &s.ring);
    rig.Finish();
    if (!s.rig_file.empty() && root.Has("image_size")) {
      root.Fail("image_size", "image_size applies to the generated ring rig only", "The rig file gives every camera's size");
    }
  }

  if (root.Has("subject")) {
    const YamlMap subject = root.Map("subject");
    sections.Add("subject", subject);
    SubjectOptions& o = s.subject;
    Read(subject, "name", &o.name);
    // Validated at their mapping's position.
    if (const auto a = ReadSection(subject, "anthropometry", "subject.anthropometry", &sections, &o.measures)) {
      o.measures.Validate(a->Where());
    }
    if (const auto mesh = ReadSection(subject, "mesh", "subject.mesh", &sections, &o.mesh)) o.mesh.Validate(mesh->Where());
    Read(subject, "upper_body", &o.upper_body);
    Read(subject, "suit_rgb", &o.suit_rgb);
    Read(subject, "top_rgb", &o.top_rgb);
    Read(subject, "skin_rgb", &o.skin_rgb);
    Read(subject, "arm_swing_gain", &o.arm_swing_gain);
    Read(subject, "arm_raise_gain", &o.arm_raise_gain);
    Read(subject, "arm_rest_abduction", &o.arm_rest_abduction);
    Read(subject, "elbow_flexion", &o.elbow_flexion);
    subject.Finish();
  }

  if (root.Has("motion")) {
    const YamlMap motion = root.Map("motion");
    sections.Add("motion", motion);
    ScenarioMotionOptions& o = s.motion;
    if (motion.Has("source")) o.source = StringToMotionSource(motion.Get<std::string>("source"), motion.Where("source"));
    if (motion.Has("file")) {
      const std::filesystem::path p = motion.Get<std::string>("file");
      o.file = p.empty() || p.is_absolute() ? p : base_dir / p;
    }
    Read(motion, "loop", &o.loop);
    Read(motion, "start_time", &o.start_time);
    Read(motion, "heading", &o.generator.heading);
    Read(motion, "start_x", &o.generator.start_x);
    Read(motion, "start_y", &o.generator.start_y);
    if (motion.Has("limit_policy")) {
      o.generator.limit_policy = StringToJointLimitPolicy(motion.Get<std::string>("limit_policy"), motion.Where("limit_policy"));
    }
    ReadSection(motion, "walking", "motion.walking", &sections, &o.generator.walking);
    ReadSection(motion, "jumping_jack", "motion.jumping_jack", &sections, &o.generator.jumping_jack);
    motion.Finish();
  }

  if (root.Has("disturbances")) {
    const YamlMap d = root.Map("disturbances");
    sections.Add("disturbances", d);
    if (d.Has("preset")) {
      s.disturbance_preset = StringToDisturbancePreset(d.Get<std::string>("preset"), d.Where("preset"));
      s.disturbances = ScenarioOptions::DefaultDisturbances(s.disturbance_preset);
    }
    DisturbanceOptions& o = s.disturbances;
    ReadSection(d, "pixel_noise", "disturbances.pixel_noise", &sections, &o.pixel_noise);
    ReadSection(d, "boxes", "disturbances.boxes", &sections, &o.boxes);
    ReadSection(d, "bars", "disturbances.bars", &sections, &o.bars);
    ReadSection(d, "dropout", "disturbances.dropout", &sections, &o.dropout);
    ReadSection(d, "motion_blur", "disturbances.motion_blur", &sections, &o.motion_blur);
    ReadSection(d, "sensor_noise", "disturbances.sensor_noise", &sections, &o.sensor_noise);
    d.Finish();
  }

  ReadSection(root, "scene", "scene", &sections, &s.scene);

  if (root.Has("timing")) {
    const YamlMap m = root.Map("timing");
    sections.Add("timing", m);
    Read(m, "time_offset_sd", &s.timing.time_offset_sd);
    Read(m, "drop_probability", &s.timing.drop_probability);
    if (m.Has("time_offsets")) {
      const YamlMap offsets = m.Map("time_offsets");
      sections.Add("timing.time_offsets", offsets);
      for (const std::string& camera : offsets.Keys()) s.timing.time_offsets[camera] = offsets.Get<double>(camera);
      offsets.Finish();
    }
    if (m.Has("dropped_frames")) {
      const YamlMap dropped = m.Map("dropped_frames");
      sections.Add("timing.dropped_frames", dropped);
      for (const std::string& camera : dropped.Keys())
        s.timing.dropped_frames[camera] = dropped.Get<std::vector<int>>(camera);
      dropped.Finish();
    }
    m.Finish();
  }

  ReadSection(root, "markers", "markers", &sections, &s.markers);
  ReadSection(root, "scan", "scan", &sections, &s.scan);
  ReadSection(root, "calibration", "calibration", &sections, &s.calibration);
  ReadSection(root, "outputs", "outputs", &sections, &s.outputs);
  if (root.Has("program")) root.Get<std::string>("program");  // written by ScenarioToYaml; informative
  root.Finish();

  const std::string problem = s.Problem();
  if (!problem.empty()) sections.FailAtField(problem);
  return s;
}

ScenarioOptions ReadScenario(const std::filesystem::path& path) {
  const std::string text = ReadFileToString(path);
  return ParseScenario(text, path.string(), path.parent_path());
}

void ApplyOverrides(const ScenarioOverrides& o, ScenarioOptions* s) {
  if (o.num_frames) {
    if (*o.num_frames < 1 || *o.num_frames > kMaxSessionFrames) {
      ThrowInputError("--frames", std::to_string(*o.num_frames) + " is out of range",
                      "Give a number of frames in [1, " + std::to_string(kMaxSessionFrames) + "]");
    }
    s->num_frames = *o.num_frames;
  }
  if (!o.image_size.empty()) {
    if (!s->rig_file.empty()) ThrowInputError("--size", "the scenario uses a rig file, which gives every camera's size");
    const size_t x = o.image_size.find('x');
    int w = 0, h = 0;
    try {
      size_t used_w = 0, used_h = 0;
      if (x == std::string::npos) throw std::invalid_argument("no x");
      w = std::stoi(o.image_size.substr(0, x), &used_w);
      h = std::stoi(o.image_size.substr(x + 1), &used_h);
      if (used_w != x || used_h != o.image_size.size() - x - 1) throw std::invalid_argument("trailing text");
    } catch (const std::exception&) {
      ThrowInputError("--size", "'" + o.image_size + "' is not WIDTHxHEIGHT", "For example --size 640x480");
    }
    if (w < 16 || h < 16 || w > 8192 || h > 8192) ThrowInputError("--size", "'" + o.image_size + "': each side must be in [16, 8192]");
    s->ring.image_width = w;
    s->ring.image_height = h;
  }
  if (o.has_seed) s->random_seed = o.random_seed;
  if (o.num_threads) {
    if (*o.num_threads < 0 || *o.num_threads > 1024) {
      ThrowInputError("--threads", std::to_string(*o.num_threads) + " is out of range",
                      "Give a number of worker threads in [0, 1024] (0: all cores)");
    }
    s->num_threads = *o.num_threads;
  }
  s->Validate("scenario '" + s->name + "' with the command-line overrides");
}

// ---- writing ------------------------------------------------------------------------------------

std::string ScenarioToYaml(const ScenarioOptions& s) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "program" << YAML::Value << VersionString();
  PutString(out, "name", s.name);
  PutInt(out, "random_seed", static_cast<long long>(s.random_seed));
  PutInt(out, "num_threads", s.num_threads);
  PutInt(out, "frames", s.num_frames);
  Put(out, "frame_rate", s.frame_rate);

  out << YAML::Key << "rig" << YAML::Value << YAML::BeginMap;
  PutString(out, "file", s.rig_file.string());
  if (s.rig_file.empty()) {
    WriteSection(out, "ring", s.ring);
  }
  out << YAML::EndMap;
  if (s.rig_file.empty()) {
    out << YAML::Key << "image_size" << YAML::Value << YAML::Flow << YAML::BeginSeq << s.ring.image_width
        << s.ring.image_height << YAML::EndSeq;
  }

  const SubjectOptions& o = s.subject;
  out << YAML::Key << "subject" << YAML::Value << YAML::BeginMap;
  PutString(out, "name", o.name);
  WriteSection(out, "anthropometry", o.measures);
  WriteSection(out, "mesh", o.mesh);
  PutBool(out, "upper_body", o.upper_body);
  PutRgb(out, "suit_rgb", o.suit_rgb);
  PutRgb(out, "top_rgb", o.top_rgb);
  PutRgb(out, "skin_rgb", o.skin_rgb);
  Put(out, "arm_swing_gain", o.arm_swing_gain);
  Put(out, "arm_raise_gain", o.arm_raise_gain);
  Put(out, "arm_rest_abduction", o.arm_rest_abduction);
  Put(out, "elbow_flexion", o.elbow_flexion);
  out << YAML::EndMap;

  const ScenarioMotionOptions& m = s.motion;
  out << YAML::Key << "motion" << YAML::Value << YAML::BeginMap;
  PutString(out, "source", MotionSourceToString(m.source));
  PutString(out, "file", m.file.string());
  PutBool(out, "loop", m.loop);
  Put(out, "start_time", m.start_time);
  Put(out, "heading", m.generator.heading);
  Put(out, "start_x", m.generator.start_x);
  Put(out, "start_y", m.generator.start_y);
  PutString(out, "limit_policy", JointLimitPolicyToString(m.generator.limit_policy));
  WriteSection(out, "walking", m.generator.walking);
  WriteSection(out, "jumping_jack", m.generator.jumping_jack);
  out << YAML::EndMap;

  const DisturbanceOptions& d = s.disturbances;
  out << YAML::Key << "disturbances" << YAML::Value << YAML::BeginMap;
  WriteSection(out, "pixel_noise", d.pixel_noise, /*flow=*/true);
  WriteSection(out, "boxes", d.boxes, /*flow=*/true);
  WriteSection(out, "bars", d.bars, /*flow=*/true);
  WriteSection(out, "dropout", d.dropout, /*flow=*/true);
  WriteSection(out, "motion_blur", d.motion_blur, /*flow=*/true);
  WriteSection(out, "sensor_noise", d.sensor_noise, /*flow=*/true);
  out << YAML::EndMap;

  WriteSection(out, "scene", s.scene);

  out << YAML::Key << "timing" << YAML::Value << YAML::BeginMap;
  Put(out, "time_offset_sd", s.timing.time_offset_sd);
  out << YAML::Key << "time_offsets" << YAML::Value << YAML::BeginMap;
  for (const auto& [camera, offset] : s.timing.time_offsets) Put(out, camera.c_str(), offset);
  out << YAML::EndMap;
  Put(out, "drop_probability", s.timing.drop_probability);
  out << YAML::Key << "dropped_frames" << YAML::Value << YAML::BeginMap;
  for (const auto& [camera, frames] : s.timing.dropped_frames)
    out << YAML::Key << camera << YAML::Value << YAML::Flow << frames;
  out << YAML::EndMap;
  out << YAML::EndMap;

  WriteSection(out, "markers", s.markers);
  WriteSection(out, "scan", s.scan);
  WriteSection(out, "calibration", s.calibration);
  WriteSection(out, "outputs", s.outputs);
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace legtrack
