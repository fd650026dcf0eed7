#include "sim/scenario.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>

#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/text.h"
#include "core/yaml_io.h"

namespace legtrack {
namespace {

constexpr ScenarioPreset kAllPresets[] = {ScenarioPreset::kClean,   ScenarioPreset::kNoise25, ScenarioPreset::kBoxes50,
                                          ScenarioPreset::kBars3,   ScenarioPreset::kDropout, ScenarioPreset::kJumping,
                                          ScenarioPreset::kSmall};

std::string Bad(const std::string& field, const std::string& value, const std::string& rule) {
  return "scenario option '" + field + "' = " + value + ": " + rule;
}
std::string Bad(const std::string& field, double value, const std::string& rule) {
  return Bad(field, FormatDouble(value), rule);
}
bool Finite(double v) { return std::isfinite(v); }

// ---- reading helpers --------------------------------------------------------------------------

template <typename T>
void Read(const YamlMap& map, const char* key, T* value) {
  if (map.Has(key)) *value = map.Get<T>(key);
}
void ReadRgb(const YamlMap& map, const char* key, std::array<int, 3>* rgb) {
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
void PutList(YAML::Emitter& out, const char* key, const std::vector<double>& values) {
  out << YAML::Key << key << YAML::Value;
  EmitNumberList(out, values);
}
void PutRgb(YAML::Emitter& out, const char* key, const std::array<int, 3>& rgb) {
  out << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq << rgb[0] << rgb[1] << rgb[2] << YAML::EndSeq;
}

// The YAML section that holds a dotted field, and the key inside it, for errors with positions.
void FailAtField(const std::map<std::string, YamlMap>& sections, const std::string& message) {
  std::string field;
  const size_t open = message.find('\'');
  if (open != std::string::npos) {
    const size_t close = message.find('\'', open + 1);
    if (close != std::string::npos) field = message.substr(open + 1, close - open - 1);
  }
  std::string section = field, key;
  while (true) {
    const size_t dot = section.rfind('.');
    key = dot == std::string::npos ? section : section.substr(dot + 1);
    section = dot == std::string::npos ? "" : section.substr(0, dot);
    auto it = sections.find(section);
    if (it != sections.end()) {
      if (it->second.Has(key)) it->second.Fail(key, message);
      it->second.Fail("", message);
    }
    if (section.empty()) break;
  }
  sections.at("").Fail("", message);
}

}  // namespace

const char* ScenarioPresetToString(ScenarioPreset preset) {
  switch (preset) {
    case ScenarioPreset::kClean: return "clean";
    case ScenarioPreset::kNoise25: return "noise25";
    case ScenarioPreset::kBoxes50: return "boxes50";
    case ScenarioPreset::kBars3: return "bars3";
    case ScenarioPreset::kDropout: return "dropout";
    case ScenarioPreset::kJumping: return "jumping";
    case ScenarioPreset::kSmall: return "small";
  }
  return "unknown";
}

std::vector<std::string> ScenarioPresetNames() {
  std::vector<std::string> names;
  for (ScenarioPreset p : kAllPresets) names.push_back(ScenarioPresetToString(p));
  return names;
}

ScenarioPreset StringToScenarioPreset(const std::string& name, const std::string& where) {
  for (ScenarioPreset p : kAllPresets) {
    if (name == ScenarioPresetToString(p)) return p;
  }
  ThrowInputError(where, "unknown scenario preset '" + name + "'", "Use one of: " + Join(ScenarioPresetNames()));
}

const char* MotionSourceToString(MotionSource source) {
  switch (source) {
    case MotionSource::kWalking: return "walking";
    case MotionSource::kJumpingJack: return "jumping_jack";
    case MotionSource::kFile: return "file";
  }
  return "unknown";
}

MotionSource StringToMotionSource(const std::string& name, const std::string& where) {
  for (MotionSource s : {MotionSource::kWalking, MotionSource::kJumpingJack, MotionSource::kFile}) {
    if (name == MotionSourceToString(s)) return s;
  }
  ThrowInputError(where, "unknown motion source '" + name + "'", "Use one of: walking, jumping_jack, file");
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

std::string ScenarioOptions::Validate() const {
  if (num_threads < 0) return Bad("num_threads", num_threads, "must be >= 0 (0: all cores)");
  if (num_frames < 1) return Bad("frames", num_frames, "must be >= 1");
  if (!(frame_rate > 0) || !Finite(frame_rate)) return Bad("frame_rate", frame_rate, "must be a finite rate > 0 Hz");
  if (rig_file.empty()) {
    std::string e = ring.Validate();
    if (!e.empty()) {
      // "ring rig option 'radius' = ..." -> name the scenario key.
      const size_t q = e.find('\'');
      return q == std::string::npos ? e : "scenario option 'rig.ring." + e.substr(q + 1);
    }
  }
  std::string e;
  if (!subject.measures.IsValid(&e)) return "scenario option 'subject.anthropometry': " + e;
  if (!subject.mesh.IsValid(&e)) return "scenario option 'subject.mesh': " + e;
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
  if (!(motion.start_time >= 0) || !Finite(motion.start_time))
    return Bad("motion.start_time", motion.start_time, "must be >= 0 s");
  e = disturbances.Validate();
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
  if (!(markers.frame_rate > 0) || !Finite(markers.frame_rate))
    return Bad("markers.frame_rate", markers.frame_rate, "must be > 0 Hz");
  if (!(markers.static_duration > 0) || !Finite(markers.static_duration))
    return Bad("markers.static_duration", markers.static_duration, "must be > 0 s");
  if (!(markers.soft_tissue_sd >= 0 && markers.soft_tissue_sd <= 0.05))
    return Bad("markers.soft_tissue_sd", markers.soft_tissue_sd, "must be in [0, 0.05] m");
  if (!(markers.soft_tissue_gain_sd >= 0 && markers.soft_tissue_gain_sd <= 0.05))
    return Bad("markers.soft_tissue_gain_sd", markers.soft_tissue_gain_sd, "must be in [0, 0.05] m/rad");
  if (!(markers.noise_sd >= 0 && markers.noise_sd <= 0.05))
    return Bad("markers.noise_sd", markers.noise_sd, "must be in [0, 0.05] m");
  if (scan.num_points < 100) return Bad("scan.num_points", scan.num_points, "must be >= 100");
  if (!(scan.noise_sd >= 0 && scan.noise_sd <= 0.05)) return Bad("scan.noise_sd", scan.noise_sd, "must be in [0, 0.05] m");
  if (calibration.num_views < 1) return Bad("calibration.num_views", calibration.num_views, "must be >= 1");
  if (!(calibration.edge_length > 0 && calibration.edge_length <= 2))
    return Bad("calibration.edge_length", calibration.edge_length, "must be in (0, 2] m");
  if (calibration.tags_per_face < 1) return Bad("calibration.tags_per_face", calibration.tags_per_face, "must be >= 1");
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
  const YamlMap root = file.RootMap();
  std::map<std::string, YamlMap> sections;
  sections.emplace("", root);
  ScenarioOptions s;
  if (root.Has("preset")) s = ScenarioForPreset(StringToScenarioPreset(root.Get<std::string>("preset"), root.Where("preset")));
  Read(root, "name", &s.name);
  ReadSeed(root, "random_seed", &s.random_seed);
  Read(root, "num_threads", &s.num_threads);
  Read(root, "frames", &s.num_frames);
  Read(root, "frame_rate", &s.frame_rate);
  if (root.Has("duration")) {
    const double duration = root.Get<double>("duration");
    if (!(duration > 0) || !Finite(duration)) root.Fail("duration", "duration must be > 0 s, got " + FormatDouble(duration));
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
    sections.emplace("rig", rig);
    if (rig.Has("file")) {
      const std::filesystem::path p = rig.Get<std::string>("file");
      s.rig_file = p.empty() || p.is_absolute() ? p : base_dir / p;
    }
    if (rig.Has("ring")) {
      const YamlMap ring = rig.Map("ring");
      sections.emplace("rig.ring", ring);
      RingRigOptions& r = s.ring;
      Read(ring, "num_cameras", &r.num_cameras);
      Read(ring, "radius", &r.radius);
      Read(ring, "height", &r.height);
      if (ring.Has("ring_centre")) {
        const auto v = ring.GetVector("ring_centre", 2);
        r.ring_centre = Eigen::Vector2d(v[0], v[1]);
      }
      if (ring.Has("target")) {
        const auto v = ring.GetVector("target", 3);
        r.target = Eigen::Vector3d(v[0], v[1], v[2]);
      }
      Read(ring, "first_azimuth", &r.first_azimuth);
      Read(ring, "vertical_fov", &r.vertical_fov);
      if (ring.Has("distortion")) r.distortion = Distortion::FromVector(Eigen::Map<const Vector5d>(ring.GetVector("distortion", 5).data()));
      Read(ring, "position_sigma", &r.position_sigma);
      Read(ring, "angle_sigma", &r.angle_sigma);
      Read(ring, "focal_sigma", &r.focal_sigma);
      Read(ring, "principal_point_sigma", &r.principal_point_sigma);
      Read(ring, "distortion_sigma", &r.distortion_sigma);
      Read(ring, "perturbation_limit", &r.perturbation_limit);
      Read(ring, "camera_names", &r.camera_names);
      ring.Finish();
    }
    rig.Finish();
    if (!s.rig_file.empty() && root.Has("image_size")) {
      root.Fail("image_size", "image_size applies to the generated ring rig only", "The rig file gives every camera's size");
    }
  }

  if (root.Has("subject")) {
    const YamlMap subject = root.Map("subject");
    sections.emplace("subject", subject);
    SubjectOptions& o = s.subject;
    Read(subject, "name", &o.name);
    if (subject.Has("anthropometry")) {
      const YamlMap a = subject.Map("anthropometry");
      sections.emplace("subject.anthropometry", a);
      AnthropometricMeasures& m = o.measures;
      Read(a, "height", &m.height);
      Read(a, "mass", &m.mass);
      Read(a, "thigh_length", &m.thigh_length);
      Read(a, "shank_length", &m.shank_length);
      Read(a, "ankle_height", &m.ankle_height);
      Read(a, "foot_length", &m.foot_length);
      Read(a, "foot_breadth", &m.foot_breadth);
      Read(a, "hip_width", &m.hip_width);
      Read(a, "pelvis_girth", &m.pelvis_girth);
      Read(a, "thigh_girth", &m.thigh_girth);
      Read(a, "shank_girth", &m.shank_girth);
      a.Finish();
      std::string e;
      if (!m.IsValid(&e)) a.Fail("", e);
    }
    if (subject.Has("mesh")) {
      const YamlMap mesh = subject.Map("mesh");
      sections.emplace("subject.mesh", mesh);
      Read(mesh, "points_around", &o.mesh.points_around);
      Read(mesh, "pelvis_rings", &o.mesh.pelvis_rings);
      Read(mesh, "thigh_rings", &o.mesh.thigh_rings);
      Read(mesh, "shank_rings", &o.mesh.shank_rings);
      Read(mesh, "foot_rings", &o.mesh.foot_rings);
      mesh.Finish();
      std::string e;
      if (!o.mesh.IsValid(&e)) mesh.Fail("", e);
    }
    Read(subject, "upper_body", &o.upper_body);
    ReadRgb(subject, "suit_rgb", &o.suit_rgb);
    ReadRgb(subject, "top_rgb", &o.top_rgb);
    ReadRgb(subject, "skin_rgb", &o.skin_rgb);
    Read(subject, "arm_swing_gain", &o.arm_swing_gain);
    Read(subject, "arm_raise_gain", &o.arm_raise_gain);
    Read(subject, "arm_rest_abduction", &o.arm_rest_abduction);
    Read(subject, "elbow_flexion", &o.elbow_flexion);
    subject.Finish();
  }

  if (root.Has("motion")) {
    const YamlMap motion = root.Map("motion");
    sections.emplace("motion", motion);
    ScenarioMotionOptions& o = s.motion;
    if (motion.Has("source")) o.source = StringToMotionSource(motion.Get<std::string>("source"), motion.Where("source"));
    if (motion.Has("file")) {
      const std::filesystem::path p = motion.Get<std::string>("file");
      o.file = p.empty() || p.is_absolute() ? p : base_dir / p;
    }
    Read(motion, "start_time", &o.start_time);
    Read(motion, "heading", &o.generator.heading);
    Read(motion, "start_x", &o.generator.start_x);
    Read(motion, "start_y", &o.generator.start_y);
    if (motion.Has("limit_policy")) o.generator.limit_policy = StringToJointLimitPolicy(motion.Get<std::string>("limit_policy"));
    if (motion.Has("walking")) {
      const YamlMap w = motion.Map("walking");
      sections.emplace("motion.walking", w);
      WalkingOptions& g = o.generator.walking;
      Read(w, "speed", &g.speed);
      Read(w, "cadence", &g.cadence);
      Read(w, "stride_length", &g.stride_length);
      Read(w, "treadmill", &g.treadmill);
      Read(w, "vertical_excursion", &g.vertical_excursion);
      Read(w, "lateral_excursion", &g.lateral_excursion);
      Read(w, "stride_time_cv", &g.stride_time_cv);
      Read(w, "amplitude_cv", &g.amplitude_cv);
      Read(w, "offset_sd", &g.offset_sd);
      w.Finish();
    }
    if (motion.Has("jumping_jack")) {
      const YamlMap j = motion.Map("jumping_jack");
      sections.emplace("motion.jumping_jack", j);
      JumpingJackOptions& g = o.generator.jumping_jack;
      Read(j, "jump_rate", &g.jump_rate);
      Read(j, "jump_height", &g.jump_height);
      Read(j, "hip_abduction", &g.hip_abduction);
      Read(j, "hip_external_rotation", &g.hip_external_rotation);
      Read(j, "knee_flexion", &g.knee_flexion);
      Read(j, "flight_knee_flexion", &g.flight_knee_flexion);
      Read(j, "flight_hip_flexion", &g.flight_hip_flexion);
      Read(j, "ankle_plantarflexion", &g.ankle_plantarflexion);
      Read(j, "ankle_share", &g.ankle_share);
      Read(j, "amplitude_cv", &g.amplitude_cv);
      j.Finish();
    }
    motion.Finish();
  }

  if (root.Has("disturbances")) {
    const YamlMap d = root.Map("disturbances");
    sections.emplace("disturbances", d);
    if (d.Has("preset")) {
      s.disturbance_preset = StringToDisturbancePreset(d.Get<std::string>("preset"), d.Where("preset"));
      s.disturbances = ScenarioOptions::DefaultDisturbances(s.disturbance_preset);
    }
    DisturbanceOptions& o = s.disturbances;
    auto sub = [&](const char* key) {
      const YamlMap m = d.Map(key);
      sections.emplace(std::string("disturbances.") + key, m);
      return m;
    };
    if (d.Has("pixel_noise")) {
      const YamlMap m = sub("pixel_noise");
      Read(m, "fraction", &o.pixel_noise.fraction);
      Read(m, "per_channel", &o.pixel_noise.per_channel);
      m.Finish();
    }
    if (d.Has("boxes")) {
      const YamlMap m = sub("boxes");
      Read(m, "count", &o.boxes.count);
      Read(m, "min_size", &o.boxes.min_size);
      Read(m, "max_size", &o.boxes.max_size);
      Read(m, "min_gray", &o.boxes.min_gray);
      Read(m, "max_gray", &o.boxes.max_gray);
      m.Finish();
    }
    if (d.Has("bars")) {
      const YamlMap m = sub("bars");
      Read(m, "count", &o.bars.count);
      Read(m, "thickness", &o.bars.thickness);
      Read(m, "min_row", &o.bars.min_row);
      Read(m, "max_row", &o.bars.max_row);
      Read(m, "min_gray", &o.bars.min_gray);
      Read(m, "max_gray", &o.bars.max_gray);
      m.Finish();
    }
    if (d.Has("dropout")) {
      const YamlMap m = sub("dropout");
      Read(m, "cameras", &o.dropout.cameras);
      Read(m, "begin_fraction", &o.dropout.begin_fraction);
      Read(m, "end_fraction", &o.dropout.end_fraction);
      m.Finish();
    }
    if (d.Has("motion_blur")) {
      const YamlMap m = sub("motion_blur");
      Read(m, "length_px", &o.motion_blur.length_px);
      Read(m, "direction", &o.motion_blur.direction);
      m.Finish();
    }
    if (d.Has("sensor_noise")) {
      const YamlMap m = sub("sensor_noise");
      Read(m, "sigma", &o.sensor_noise.sigma);
      m.Finish();
    }
    d.Finish();
  }

  if (root.Has("scene")) {
    const YamlMap m = root.Map("scene");
    sections.emplace("scene", m);
    Read(m, "supersample", &s.scene.supersample);
    Read(m, "lighting_amplitude", &s.scene.lighting_amplitude);
    Read(m, "lighting_period", &s.scene.lighting_period);
    m.Finish();
  }

  if (root.Has("timing")) {
    const YamlMap m = root.Map("timing");
    sections.emplace("timing", m);
    Read(m, "time_offset_sd", &s.timing.time_offset_sd);
    Read(m, "drop_probability", &s.timing.drop_probability);
    if (m.Has("time_offsets")) {
      const YamlMap offsets = m.Map("time_offsets");
      sections.emplace("timing.time_offsets", offsets);
      for (const std::string& camera : offsets.Keys()) s.timing.time_offsets[camera] = offsets.Get<double>(camera);
      offsets.Finish();
    }
    if (m.Has("dropped_frames")) {
      const YamlMap dropped = m.Map("dropped_frames");
      sections.emplace("timing.dropped_frames", dropped);
      for (const std::string& camera : dropped.Keys())
        s.timing.dropped_frames[camera] = dropped.Get<std::vector<int>>(camera);
      dropped.Finish();
    }
    m.Finish();
  }

  if (root.Has("markers")) {
    const YamlMap m = root.Map("markers");
    sections.emplace("markers", m);
    Read(m, "frame_rate", &s.markers.frame_rate);
    Read(m, "static_duration", &s.markers.static_duration);
    Read(m, "soft_tissue_sd", &s.markers.soft_tissue_sd);
    Read(m, "soft_tissue_gain_sd", &s.markers.soft_tissue_gain_sd);
    Read(m, "noise_sd", &s.markers.noise_sd);
    m.Finish();
  }
  if (root.Has("scan")) {
    const YamlMap m = root.Map("scan");
    sections.emplace("scan", m);
    Read(m, "num_points", &s.scan.num_points);
    Read(m, "noise_sd", &s.scan.noise_sd);
    m.Finish();
  }
  if (root.Has("calibration")) {
    const YamlMap m = root.Map("calibration");
    sections.emplace("calibration", m);
    Read(m, "num_views", &s.calibration.num_views);
    Read(m, "edge_length", &s.calibration.edge_length);
    Read(m, "tags_per_face", &s.calibration.tags_per_face);
    Read(m, "face_dpi", &s.calibration.face_dpi);
    Read(m, "samples_per_axis", &s.calibration.samples_per_axis);
    m.Finish();
  }
  if (root.Has("outputs")) {
    const YamlMap m = root.Map("outputs");
    sections.emplace("outputs", m);
    Read(m, "images", &s.outputs.images);
    Read(m, "truth_buffers", &s.outputs.truth_buffers);
    Read(m, "markers", &s.outputs.markers);
    Read(m, "scan", &s.outputs.scan);
    Read(m, "calibration", &s.outputs.calibration);
    Read(m, "preview", &s.outputs.preview);
    m.Finish();
  }
  if (root.Has("program")) root.Get<std::string>("program");  // written by ScenarioToYaml; informative
  root.Finish();

  const std::string problem = s.Validate();
  if (!problem.empty()) FailAtField(sections, problem);
  return s;
}

ScenarioOptions ReadScenario(const std::filesystem::path& path) {
  const std::string text = ReadFileToString(path);
  return ParseScenario(text, path.string(), path.parent_path());
}

void ApplyOverrides(const ScenarioOverrides& o, ScenarioOptions* s) {
  if (o.num_frames != 0) {
    if (o.num_frames < 0) ThrowInputError("--frames", "frames must be >= 1, got " + std::to_string(o.num_frames));
    s->num_frames = o.num_frames;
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
  if (o.num_threads >= 0) s->num_threads = o.num_threads;
  const std::string problem = s->Validate();
  if (!problem.empty()) ThrowInputError("scenario '" + s->name + "' with the command-line overrides", problem);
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
    const RingRigOptions& r = s.ring;
    out << YAML::Key << "ring" << YAML::Value << YAML::BeginMap;
    PutInt(out, "num_cameras", r.num_cameras);
    Put(out, "radius", r.radius);
    Put(out, "height", r.height);
    PutList(out, "ring_centre", {r.ring_centre.x(), r.ring_centre.y()});
    PutList(out, "target", {r.target.x(), r.target.y(), r.target.z()});
    Put(out, "first_azimuth", r.first_azimuth);
    Put(out, "vertical_fov", r.vertical_fov);
    PutList(out, "distortion", {r.distortion.k1, r.distortion.k2, r.distortion.p1, r.distortion.p2, r.distortion.k3});
    Put(out, "position_sigma", r.position_sigma);
    Put(out, "angle_sigma", r.angle_sigma);
    Put(out, "focal_sigma", r.focal_sigma);
    Put(out, "principal_point_sigma", r.principal_point_sigma);
    Put(out, "distortion_sigma", r.distortion_sigma);
    Put(out, "perturbation_limit", r.perturbation_limit);
    out << YAML::Key << "camera_names" << YAML::Value << YAML::Flow << r.camera_names;
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  if (s.rig_file.empty()) {
    out << YAML::Key << "image_size" << YAML::Value << YAML::Flow << YAML::BeginSeq << s.ring.image_width
        << s.ring.image_height << YAML::EndSeq;
  }

  const SubjectOptions& o = s.subject;
  out << YAML::Key << "subject" << YAML::Value << YAML::BeginMap;
  PutString(out, "name", o.name);
  out << YAML::Key << "anthropometry" << YAML::Value << YAML::BeginMap;
  Put(out, "height", o.measures.height);
  Put(out, "mass", o.measures.mass);
  Put(out, "thigh_length", o.measures.thigh_length);
  Put(out, "shank_length", o.measures.shank_length);
  Put(out, "ankle_height", o.measures.ankle_height);
  Put(out, "foot_length", o.measures.foot_length);
  Put(out, "foot_breadth", o.measures.foot_breadth);
  Put(out, "hip_width", o.measures.hip_width);
  Put(out, "pelvis_girth", o.measures.pelvis_girth);
  Put(out, "thigh_girth", o.measures.thigh_girth);
  Put(out, "shank_girth", o.measures.shank_girth);
  out << YAML::EndMap;
  out << YAML::Key << "mesh" << YAML::Value << YAML::BeginMap;
  PutInt(out, "points_around", o.mesh.points_around);
  PutInt(out, "pelvis_rings", o.mesh.pelvis_rings);
  PutInt(out, "thigh_rings", o.mesh.thigh_rings);
  PutInt(out, "shank_rings", o.mesh.shank_rings);
  PutInt(out, "foot_rings", o.mesh.foot_rings);
  out << YAML::EndMap;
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
  Put(out, "start_time", m.start_time);
  Put(out, "heading", m.generator.heading);
  Put(out, "start_x", m.generator.start_x);
  Put(out, "start_y", m.generator.start_y);
  PutString(out, "limit_policy", JointLimitPolicyToString(m.generator.limit_policy));
  const WalkingOptions& w = m.generator.walking;
  out << YAML::Key << "walking" << YAML::Value << YAML::BeginMap;
  Put(out, "speed", w.speed);
  Put(out, "cadence", w.cadence);
  Put(out, "stride_length", w.stride_length);
  PutBool(out, "treadmill", w.treadmill);
  Put(out, "vertical_excursion", w.vertical_excursion);
  Put(out, "lateral_excursion", w.lateral_excursion);
  Put(out, "stride_time_cv", w.stride_time_cv);
  Put(out, "amplitude_cv", w.amplitude_cv);
  Put(out, "offset_sd", w.offset_sd);
  out << YAML::EndMap;
  const JumpingJackOptions& j = m.generator.jumping_jack;
  out << YAML::Key << "jumping_jack" << YAML::Value << YAML::BeginMap;
  Put(out, "jump_rate", j.jump_rate);
  Put(out, "jump_height", j.jump_height);
  Put(out, "hip_abduction", j.hip_abduction);
  Put(out, "hip_external_rotation", j.hip_external_rotation);
  Put(out, "knee_flexion", j.knee_flexion);
  Put(out, "flight_knee_flexion", j.flight_knee_flexion);
  Put(out, "flight_hip_flexion", j.flight_hip_flexion);
  Put(out, "ankle_plantarflexion", j.ankle_plantarflexion);
  Put(out, "ankle_share", j.ankle_share);
  Put(out, "amplitude_cv", j.amplitude_cv);
  out << YAML::EndMap;
  out << YAML::EndMap;

  const DisturbanceOptions& d = s.disturbances;
  out << YAML::Key << "disturbances" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "pixel_noise" << YAML::Value << YAML::Flow << YAML::BeginMap;
  Put(out, "fraction", d.pixel_noise.fraction);
  PutBool(out, "per_channel", d.pixel_noise.per_channel);
  out << YAML::EndMap;
  out << YAML::Key << "boxes" << YAML::Value << YAML::Flow << YAML::BeginMap;
  PutInt(out, "count", d.boxes.count);
  Put(out, "min_size", d.boxes.min_size);
  Put(out, "max_size", d.boxes.max_size);
  PutInt(out, "min_gray", d.boxes.min_gray);
  PutInt(out, "max_gray", d.boxes.max_gray);
  out << YAML::EndMap;
  out << YAML::Key << "bars" << YAML::Value << YAML::Flow << YAML::BeginMap;
  PutInt(out, "count", d.bars.count);
  Put(out, "thickness", d.bars.thickness);
  Put(out, "min_row", d.bars.min_row);
  Put(out, "max_row", d.bars.max_row);
  PutInt(out, "min_gray", d.bars.min_gray);
  PutInt(out, "max_gray", d.bars.max_gray);
  out << YAML::EndMap;
  out << YAML::Key << "dropout" << YAML::Value << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "cameras" << YAML::Value << YAML::Flow << d.dropout.cameras;
  Put(out, "begin_fraction", d.dropout.begin_fraction);
  Put(out, "end_fraction", d.dropout.end_fraction);
  out << YAML::EndMap;
  out << YAML::Key << "motion_blur" << YAML::Value << YAML::Flow << YAML::BeginMap;
  Put(out, "length_px", d.motion_blur.length_px);
  Put(out, "direction", d.motion_blur.direction);
  out << YAML::EndMap;
  out << YAML::Key << "sensor_noise" << YAML::Value << YAML::Flow << YAML::BeginMap;
  Put(out, "sigma", d.sensor_noise.sigma);
  out << YAML::EndMap;
  out << YAML::EndMap;

  out << YAML::Key << "scene" << YAML::Value << YAML::BeginMap;
  PutInt(out, "supersample", s.scene.supersample);
  Put(out, "lighting_amplitude", s.scene.lighting_amplitude);
  Put(out, "lighting_period", s.scene.lighting_period);
  out << YAML::EndMap;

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

  out << YAML::Key << "markers" << YAML::Value << YAML::BeginMap;
  Put(out, "frame_rate", s.markers.frame_rate);
  Put(out, "static_duration", s.markers.static_duration);
  Put(out, "soft_tissue_sd", s.markers.soft_tissue_sd);
  Put(out, "soft_tissue_gain_sd", s.markers.soft_tissue_gain_sd);
  Put(out, "noise_sd", s.markers.noise_sd);
  out << YAML::EndMap;
  out << YAML::Key << "scan" << YAML::Value << YAML::BeginMap;
  PutInt(out, "num_points", s.scan.num_points);
  Put(out, "noise_sd", s.scan.noise_sd);
  out << YAML::EndMap;
  out << YAML::Key << "calibration" << YAML::Value << YAML::BeginMap;
  PutInt(out, "num_views", s.calibration.num_views);
  Put(out, "edge_length", s.calibration.edge_length);
  PutInt(out, "tags_per_face", s.calibration.tags_per_face);
  Put(out, "face_dpi", s.calibration.face_dpi);
  PutInt(out, "samples_per_axis", s.calibration.samples_per_axis);
  out << YAML::EndMap;
  out << YAML::Key << "outputs" << YAML::Value << YAML::BeginMap;
  PutBool(out, "images", s.outputs.images);
  PutBool(out, "truth_buffers", s.outputs.truth_buffers);
  PutBool(out, "markers", s.outputs.markers);
  PutBool(out, "scan", s.outputs.scan);
  PutBool(out, "calibration", s.outputs.calibration);
  PutBool(out, "preview", s.outputs.preview);
  out << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace legtrack
