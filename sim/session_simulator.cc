#include "sim/session_simulator.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <optional>
#include <set>
#include <sstream>

#include "calib/target_generator.h"
#include "calib/target_quads.h"
#include "capture/trc.h"
#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/image_file.h"
#include "core/log.h"
#include "core/output_transaction.h"
#include "core/parallel.h"
#include "core/rig_io.h"
#include "core/text.h"
#include "core/yaml_io.h"
#include "model/model_io.h"
#include "model/model_tool.h"
#include "model/motion_io.h"
#include "render/picture.h"
#include "render/textured_scene.h"
#include "sim/markers.h"
#include "sim/random.h"
#include "sim/scan.h"

namespace legtrack {

namespace {

constexpr std::uint64_t kStreamTimeOffset = 201;
constexpr std::uint64_t kStreamDrop = 202;
constexpr std::uint64_t kStreamLighting = 203;
constexpr std::uint64_t kStreamCube = 204;
constexpr std::uint64_t kStreamLab = 205;
constexpr double kMotionSampleRate = 240.0;  // generated motion: fine enough for linear interpolation

int ResolveThreads(int requested) { return requested > 0 ? requested : DefaultThreadCount(); }

// Runs body(i, state) for i in [0, n) on the project's pool (core/parallel.h) with `threads`
// threads; each worker makes its state (scratch buffers) with make_state() at its first item. The
// first exception is rethrown here.
template <typename MakeState, typename Body>
void ParallelFor(int n, int threads, MakeState make_state, Body body) {
  using State = decltype(make_state());
  const ParallelOptions options{.num_threads = std::max(1, threads)};
  std::vector<std::optional<State>> states(MaxWorkers(options));
  legtrack::ParallelFor(
      0, n,
      [&](int64_t i) {
        std::optional<State>& state = states[WorkerIndex()];
        if (!state) state.emplace(make_state());
        body(static_cast<int>(i), *state);
      },
      options);
}

double CycleDuration(const MotionOptions& o) {
  if (o.kind == MotionKind::kJumpingJack) return 120.0 / o.jumping_jack.jump_rate;
  if (o.walking.cadence > 0) return 120.0 / o.walking.cadence;
  return o.walking.stride_length / o.walking.speed;
}

ImageU16 IdImage(const ImageI32& ids) {
  ImageU16 out(ids.width, ids.height, 1, 0);
  for (size_t i = 0; i < ids.data.size(); ++i) out.data[i] = static_cast<uint16_t>(ids.data[i] + 1);
  return out;
}

void EmitRigid(YAML::Emitter& out, const Rigid3d& t) {
  out << YAML::Key << "R" << YAML::Value;
  EmitNumberList(out, {t.rotation(0, 0), t.rotation(0, 1), t.rotation(0, 2), t.rotation(1, 0), t.rotation(1, 1),
                       t.rotation(1, 2), t.rotation(2, 0), t.rotation(2, 1), t.rotation(2, 2)});
  out << YAML::Key << "t" << YAML::Value;
  EmitNumberList(out, {t.translation.x(), t.translation.y(), t.translation.z()});
}

// Cube poses through the volume (seeded), the last on the floor at the ring centre.
std::vector<Rigid3d> CubePoses(const ScenarioOptions& s) {
  std::vector<Rigid3d> poses;
  SeededRandom random(DeriveSeed(s.random_seed, "cube", kEveryFrame, kStreamCube));
  const Eigen::Vector3d centre(s.ring.ring_centre.x(), s.ring.ring_centre.y(), 0.0);
  for (int k = 0; k + 1 < s.calibration.num_views; ++k) {
    // Held by a person walking through the volume (by default 0.4-1.4 m high, within 0.6 m of the
    // centre: CalibrationViewOptions), turned about z at random and tilted up to ~35 degrees, so
    // every camera sees two or three faces.
    const double yaw = random.Uniform(0.0, 2.0 * M_PI);
    const Eigen::Vector3d tilt(random.Uniform(-0.6, 0.6), random.Uniform(-0.6, 0.6), 0.0);
    const Eigen::Matrix3d R = ExpSO3(Eigen::Vector3d(0, 0, yaw)) * ExpSO3(tilt);
    const CalibrationViewOptions& c = s.calibration;
    const Eigen::Vector3d t =
        centre + Eigen::Vector3d(random.Uniform(-c.volume_half_width, c.volume_half_width),
                                 random.Uniform(-c.volume_half_width, c.volume_half_width),
                                 random.Uniform(c.min_height, c.max_height));
    poses.emplace_back(R, t);
  }
  const double yaw = random.Uniform(0.0, 2.0 * M_PI);
  poses.emplace_back(ExpSO3(Eigen::Vector3d(0, 0, yaw)), centre + Eigen::Vector3d(0, 0, s.calibration.edge_length / 2));
  return poses;
}

// The end of a loop through a recorded motion: the frame, at least 0.6 s after the first, whose joint
// angles over 3 frames are closest (sum of squares) to the first 3 frames'. -1 when the motion is
// too short for one.
int LoopEnd(const Motion& m) {
  const int n = static_cast<int>(m.NumFrames());
  int best = -1;
  double best_cost = 0.0;
  for (int k = 1; k + 2 < n; ++k) {
    if (m.times[k] - m.times[0] < 0.6) continue;
    double cost = 0.0;
    for (int d = 0; d < 3; ++d) cost += (m.poses[k + d].angles - m.poses[d].angles).squaredNorm();
    if (best < 0 || cost < best_cost) {
      best = k;
      best_cost = cost;
    }
  }
  return best;
}

// ScenarioMotionOptions::loop: the recording's frames [0, end) repeated until `duration` seconds
// after its first time, the pelvis's horizontal displacement over a loop removed linearly and its
// mean horizontal position put at `centre`.
Motion LoopInPlace(const Motion& m, double duration, const Eigen::Vector2d& centre, const std::string& file,
                   double* period_out) {
  const int end = LoopEnd(m);
  if (end < 0) {
    ThrowInputError(file, "lasts " + FormatDouble(m.times.back() - m.times.front()) + " s, too short to loop (motion.loop)",
                    "Give a recording of at least one stride (1 s), or set motion.loop: false");
  }
  const double period = m.times[end] - m.times[0];
  *period_out = period;
  const Eigen::Vector2d drift = m.poses[end].world_from_pelvis.translation.head<2>() -
                                m.poses[0].world_from_pelvis.translation.head<2>();
  std::vector<LegPose> loop(m.poses.begin(), m.poses.begin() + end);
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (int i = 0; i < end; ++i) {
    Eigen::Vector3d t = loop[i].world_from_pelvis.translation;
    t.head<2>() -= drift * (m.times[i] - m.times[0]) / period;
    loop[i].world_from_pelvis.translation = t;
    mean += t.head<2>() / end;
  }
  Motion out;
  out.sample_rate = m.sample_rate;
  for (int r = 0; out.times.empty() || out.times.back() - m.times[0] < duration; ++r) {
    for (int i = 0; i < end; ++i) {
      out.times.push_back(m.times[i] + r * period);
      out.poses.push_back(loop[i]);
      out.poses.back().world_from_pelvis.translation.head<2>() += centre - mean;
    }
  }
  return out;
}

}  // namespace

// ---- SessionScene -------------------------------------------------------------------------------

SessionScene::~SessionScene() = default;

SessionScene::SessionScene(const ScenarioOptions& scenario) : scenario_(scenario) {
  scenario_.Validate("scenario '" + scenario_.name + "'");
  ScenarioOptions& s = scenario_;
  num_threads_ = ResolveThreads(s.num_threads);
  s.disturbances.random_seed = s.random_seed;

  // Rig.
  if (!s.rig_file.empty()) {
    rig_ = ReadRig(s.rig_file);
  } else {
    RingRigOptions ring = s.ring;
    ring.random_seed = s.random_seed;
    s.ring.random_seed = s.random_seed;
    rig_ = GenerateRingRig(ring);
  }
  auto require_camera = [&](const std::string& name, const std::string& where) {
    if (rig_.IndexOf(name) < 0) {
      ThrowInputError("scenario '" + s.name + "', " + where, "camera '" + name + "' is not in the rig",
                      "The rig's cameras are: " + Join(rig_.CameraNames()));
    }
  };
  for (std::string& name : s.disturbances.dropout.cameras) {
    if (name == kFirstCameraPlaceholder) name = rig_.cameras.front().name;
    require_camera(name, "disturbances.dropout.cameras");
  }
  for (const auto& [name, offset] : s.timing.time_offsets) require_camera(name, "timing.time_offsets");
  for (const auto& [name, frames] : s.timing.dropped_frames) require_camera(name, "timing.dropped_frames");

  // The request's size, before anything is allocated or rendered.
  {
    double pixels = 0.0;
    for (const Camera& camera : rig_.cameras) pixels += static_cast<double>(camera.width) * camera.height;
    const double views = static_cast<double>(s.num_frames) * rig_.cameras.size();
    if (views > kMaxSessionViews) {
      const double bytes_per_pixel = (s.outputs.images ? 3 : 0) + (s.outputs.truth_buffers ? 6 : 0);
      ThrowInputError("scenario '" + s.name + "'",
                      CountOf(s.num_frames, "frame") + " x " + CountOf(rig_.cameras.size(), "camera") + " are " +
                          std::to_string(std::llround(views)) + " views to render, about " +
                          std::to_string(std::llround(pixels * s.num_frames * bytes_per_pixel / 1e9)) +
                          " GB of images and truth buffers before compression; at most " +
                          std::to_string(std::llround(kMaxSessionViews)) + " views are simulated",
                      "Simulate fewer frames (--frames) or cameras");
    }
  }

  // Subject.
  LegModelDefinition definition = GenerateLegModelDefinition(s.subject.measures, s.subject.mesh);
  definition.name = s.subject.name;
  subject_ = std::make_unique<LegModel>(LegModel::FromDefinition(std::move(definition), "subject"));
  body_ = std::make_unique<SubjectBody>(*subject_, s.subject);
  if (body_->num_triangles() >= 65535) {
    ThrowInputError("scenario '" + s.name + "', subject.mesh",
                    "the subject has " + std::to_string(body_->num_triangles()) +
                        " triangles, more than 16-bit triangle id images hold (65534)",
                    "Use fewer points_around or rings");
  }

  // Time offsets and dropped frames.
  session_.frame_rate = s.frame_rate;
  session_.num_frames = s.num_frames;
  double max_offset = 0.0;
  dropped_.assign(rig_.cameras.size(), std::vector<uint8_t>(s.num_frames, 0));
  for (size_t c = 0; c < rig_.cameras.size(); ++c) {
    SessionCamera camera;
    camera.name = rig_.cameras[c].name;
    if (c > 0 && s.timing.time_offset_sd > 0) {
      SeededRandom random(DeriveSeed(s.random_seed, camera.name, kEveryFrame, kStreamTimeOffset));
      camera.time_offset = random.TruncatedNormal(s.timing.time_offset_sd, 3.0);
    }
    if (auto it = s.timing.time_offsets.find(camera.name); it != s.timing.time_offsets.end()) camera.time_offset = it->second;
    max_offset = std::max(max_offset, std::abs(camera.time_offset));
    for (int f = 0; f < s.num_frames; ++f) {
      if (s.timing.drop_probability > 0) {
        SeededRandom random(DeriveSeed(s.random_seed, camera.name, f, kStreamDrop));
        if (random.Uniform01() < s.timing.drop_probability) dropped_[c][f] = 1;
      }
    }
    if (auto it = s.timing.dropped_frames.find(camera.name); it != s.timing.dropped_frames.end()) {
      for (int f : it->second) dropped_[c][f] = 1;
    }
    for (int f = 0; f < s.num_frames; ++f) {
      if (dropped_[c][f]) camera.dropped_frames.push_back(f);
    }
    session_.cameras.push_back(camera);
  }
  if (!(s.motion.start_time >= max_offset)) {
    ThrowInputError("scenario '" + s.name + "', motion.start_time",
                    "start_time " + FormatDouble(s.motion.start_time) + " s is below the largest camera time offset " +
                        FormatDouble(max_offset) + " s: a camera would see the motion before it starts",
                    "Raise motion.start_time");
  }

  // Motion.
  const double session_duration = (s.num_frames - 1) / s.frame_rate + max_offset;
  const double marker_duration = (s.num_frames - 1) / s.frame_rate;
  if (s.motion.source == MotionSource::kFile) {
    motion_ = s.motion.file.extension() == ".mot" ? ReadMotionMot(s.motion.file) : ReadMotionCsv(s.motion.file);
    if (s.motion.loop) {
      const double recorded = motion_.times.back() - motion_.times.front();
      double period = 0.0;
      motion_ = LoopInPlace(motion_, s.motion.start_time + session_duration + 0.1,
                            Eigen::Vector2d(s.motion.generator.start_x, s.motion.generator.start_y), s.motion.file.string(),
                            &period);
      warnings_.push_back("the motion file " + s.motion.file.string() + " (" + FormatDouble(recorded) +
                          " s) is looped in place every " + FormatDouble(period) + " s (motion.loop)");
    }
    motion_time_zero_ = motion_.times.front() + s.motion.start_time;
    const double needed = motion_time_zero_ + session_duration;
    if (needed > motion_.times.back() + 1e-9) {
      warnings_.push_back("the motion file " + s.motion.file.string() + " ends at " + FormatDouble(motion_.times.back()) +
                          " s, before the session's last exposure at " + FormatDouble(needed) +
                          " s: the last pose is held");
    }
  } else {
    MotionOptions o = s.motion.generator;
    o.kind = s.motion.source == MotionSource::kJumpingJack ? MotionKind::kJumpingJack : MotionKind::kWalking;
    o.sample_rate = kMotionSampleRate;
    o.body_height = s.subject.measures.height;
    o.random_seed = s.random_seed;
    const double needed = s.motion.start_time + std::max(session_duration, marker_duration) + 0.5;
    o.num_cycles = std::max(1, static_cast<int>(std::ceil(needed / CycleDuration(o) * 1.15)) + 1);
    motion_ = GenerateMotionForModel(*subject_, o);
    motion_time_zero_ = s.motion.start_time;
  }

  // Cameras that see nothing of the subject: the subject's bounding box over the session.
  {
    Eigen::AlignedBox3d box;
    LegState state(*subject_);
    std::vector<Eigen::Vector3d> vertices;
    for (int f = 0; f < s.num_frames; f += std::max(1, s.num_frames / 20)) {
      body_->Pose(PoseAtTime(motion_, motion_time_zero_ + f / s.frame_rate), &state, &vertices);
      for (int v = 0; v < subject_->num_vertices(); ++v) box.extend(vertices[v]);
    }
    for (const std::string& name : CamerasNotSeeing(rig_, box)) {
      warnings_.push_back("camera '" + name + "' sees nothing of the subject in any frame (its images show the empty lab)");
    }
  }

  SeededRandom lighting(DeriveSeed(s.random_seed, "lighting", kEveryFrame, kStreamLighting));
  lighting_phase_ = lighting.Uniform(0.0, 2.0 * M_PI);

  backgrounds_.resize(rig_.cameras.size());
  const std::uint64_t lab_seed = DeriveSeed(s.random_seed, "lab", kEveryFrame, kStreamLab);
  ParallelFor(
      static_cast<int>(rig_.cameras.size()), num_threads_, [] { return 0; },
      [&](int c, int&) { backgrounds_[c] = RenderLabBackground(rig_.cameras[c], s.scene.supersample, lab_seed); });
}

Motion SessionScene::TruthMotion() const {
  Motion truth;
  truth.sample_rate = scenario_.frame_rate;
  truth.first_frame = 0;
  for (int f = 0; f < scenario_.num_frames; ++f) {
    const double t = f / scenario_.frame_rate;
    truth.times.push_back(t);
    truth.poses.push_back(PoseAtTime(motion_, motion_time_zero_ + t));
  }
  return truth;
}

bool SessionScene::IsDropped(int camera, int frame) const { return dropped_[camera][frame] != 0; }

double SessionScene::LightingGain(double t) const {
  return 1.0 + scenario_.scene.lighting_amplitude * std::sin(2.0 * M_PI * t / scenario_.scene.lighting_period + lighting_phase_);
}

std::unique_ptr<SessionScene::Workspace> SessionScene::NewWorkspace() const {
  return std::make_unique<Workspace>(*body_, scenario_.scene.supersample);
}

void SessionScene::RenderView(int camera, int frame, Workspace* ws, RenderedView* view, ImageU8* disturbed,
                              DisturbanceReport* report) const {
  const Camera& cam = rig_.cameras[camera];
  const double t = session_.FrameTime(session_.cameras[camera], frame);
  body_->Pose(PoseAtTime(motion_, motion_time_zero_ + t), &ws->state, &ws->vertices);
  ws->renderer.Render(cam, ws->vertices, backgrounds_[camera], LightingGain(t), view);
  *disturbed = view->image;
  DisturbanceFrame df;
  df.camera = cam.name;
  df.frame = frame;
  df.num_frames = scenario_.num_frames;
  if (IsDroppedOut(scenario_.disturbances.dropout, cam.name, frame, scenario_.num_frames)) {
    ws->person_mask = ImageU8(cam.width, cam.height, 1, 0);
    for (size_t i = 0; i < view->coverage.data.size(); ++i) ws->person_mask.data[i] = view->coverage.data[i] ? 255 : 0;
    df.person_mask = &ws->person_mask;
    df.background = &view->background;
  }
  *report = ApplyDisturbances(scenario_.disturbances, df, disturbed);
}

// ---- SimulateSession ----------------------------------------------------------------------------

std::string SimulationSummary::BriefReport() const {
  std::ostringstream out;
  out << "session " << folder.string() << ": " << CountOf(num_frames, "frame") << " x " << CountOf(num_cameras, "camera")
      << ", " << CountOf(images_written, "image") << ", " << dropped_frames << " dropped; " << FormatDouble(std::round(seconds * 100) / 100)
      << " s (" << FormatDouble(std::round(views_per_second * 10) / 10) << " views/s)";
  if (!warnings.empty()) out << "; " << CountOf(warnings.size(), "warning");
  return out.str();
}

namespace {

void WriteSessionFiles(const SessionScene& scene, const std::filesystem::path& dir, const SimulateRunOptions& run,
                       SimulationSummary* summary) {
  const ScenarioOptions& s = scene.scenario();
  const Rig& rig = scene.rig();
  const LegModel& subject = scene.subject();
  const SubjectBody& body = scene.body();
  const int num_cameras = static_cast<int>(rig.cameras.size());
  std::filesystem::create_directories(dir);

  WriteFileAtomically(dir / "scenario.yaml", ScenarioToYaml(s));
  WriteRig(dir / "rig.yaml", rig);
  WriteSessionConfig(dir / "session.yaml", scene.session());

  // Ground truth: subject, motion, segment table.
  WriteLegModel(dir / "truth" / "subject.yaml", subject);
  const Motion truth = scene.TruthMotion();
  WriteMotionCsv(dir / "truth" / "angles.csv", truth);
  WriteMotionMot(dir / "truth" / "angles.mot", truth, s.name);
  {
    YAML::Emitter out;
    out << YAML::BeginMap;
    out << YAML::Key << "program" << YAML::Value << VersionString();
    out << YAML::Key << "encoding" << YAML::Value
        << "segment_id and triangle_id PNGs are 16-bit: value = id + 1, 0 = background";
    out << YAML::Key << "num_leg_triangles" << YAML::Value << body.num_leg_triangles();
    out << YAML::Key << "num_triangles" << YAML::Value << body.num_triangles();
    out << YAML::Key << "segments" << YAML::Value << YAML::BeginSeq;
    for (size_t k = 0; k < body.segment_names().size(); ++k) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "id" << YAML::Value << k << YAML::Key << "name" << YAML::Value
          << body.segment_names()[k] << YAML::Key << "leg_model" << YAML::Value << body.IsLegSegment(static_cast<int>(k))
          << YAML::EndMap;
    }
    out << YAML::EndSeq << YAML::EndMap;
    WriteYamlAtomically(dir / "truth" / "segments.yaml", out);
  }
  const Rigid3d standing_at_centre = [&] {
    Rigid3d t = subject.StandingPose().world_from_pelvis;
    t.translation.x() += s.ring.ring_centre.x();
    t.translation.y() += s.ring.ring_centre.y();
    return t;
  }();
  if (s.outputs.scan) {
    WriteScanPly(dir / "truth" / "scan.ply", SimulateSurfaceScan(subject, standing_at_centre, s.scan, s.random_seed));
  }
  if (s.outputs.markers) {
    WriteTrc(dir / "markers" / "static.trc", SimulateStaticTrial(subject, standing_at_centre, s.markers, s.random_seed));
    const int samples = std::max(1, static_cast<int>(std::floor((s.num_frames - 1) / s.frame_rate * s.markers.frame_rate + 1e-9)) + 1);
    WriteTrc(dir / "markers" / "motion.trc",
             SimulateMarkerTrial(subject, scene.motion(), scene.motion_time_zero(), samples, s.markers, s.random_seed, "motion"));
  }
  if (s.outputs.calibration) {
    CubeTargetOptions cube;
    cube.edge_length = s.calibration.edge_length;
    cube.tags_per_face = s.calibration.tags_per_face;
    // A tenth of a cell: exactly the tag36h11 quiet zone (one code cell of the 8-cell quad).
    cube.margin = 0.1 * s.calibration.edge_length / s.calibration.tags_per_face;
    const Target target =
        WriteTargetAndImages(dir / "calibration" / "cube.yaml", MakeCubeTarget(cube, s.calibration.face_dpi));
    const std::vector<Rigid3d> poses = CubePoses(s);
    // The faces as textures (calib/target_quads.h): the layout puts every tag and its quiet zone on a
    // grid of code cells (a face is tags_per_face x 10 code cells across), so two texels per code cell
    // are the printed sheet exactly; each face is drawn edge_length x edge_length, the cube's face (the
    // sheet's size_m is rounded up to whole dots at its DPI, 0.38 mm more at 40 dpi; a texture
    // stretched over size_m would move the texel grid off the code cells, 0.07 px at the far tags'
    // edges at 1280x1024).
    TargetQuadOptions faces;  // printed black and white under the lab's light (the defaults)
    faces.face_edge_m = s.calibration.edge_length;
    faces.texel_m = s.calibration.edge_length / (20 * s.calibration.tags_per_face);
    // The views: every camera sees every cube pose (one pose per image, the cube carried through the
    // volume), gray 8-bit, exact area sampling through the distorted camera, sensor noise.
    ParallelFor(
        num_cameras, scene.num_threads(), [] { return 0; },
        [&](int c, int&) {
          const Camera& camera = rig.cameras[c];
          const CameraRayTable rays(camera, s.calibration.samples_per_axis);
          for (size_t k = 0; k < poses.size(); ++k) {
            TexturedScene cube_scene;
            cube_scene.quads = TargetQuads(target, poses[k], faces);
            cube_scene.floor.checker_dark = 95;
            cube_scene.floor.checker_light = 140;
            TexturedRenderOptions options;
            options.samples_per_axis = rays.samples_per_axis();
            options.noise_sigma = s.disturbances.sensor_noise.sigma;
            options.random_seed = DeriveSeed(s.random_seed, camera.name, static_cast<std::int64_t>(k), kStreamCube + 1);
            char name[32];
            std::snprintf(name, sizeof name, "view_%03zu.png", k);
            WritePng(dir / "calibration" / camera.name / name,
                             RenderTexturedScene(rays, camera.cam_from_world, cube_scene, options));
          }
        });
    YAML::Emitter out;
    out << YAML::BeginMap;
    out << YAML::Key << "program" << YAML::Value << VersionString();
    out << YAML::Key << "target" << YAML::Value << "cube.yaml";
    out << YAML::Key << "frame" << YAML::Value << "world_from_cube: X_world = R X_cube + t (metres)";
    out << YAML::Key << "views" << YAML::Value << YAML::BeginSeq;
    for (size_t k = 0; k < poses.size(); ++k) {
      out << YAML::BeginMap;
      char name[32];
      std::snprintf(name, sizeof name, "view_%03zu", k);
      out << YAML::Key << "name" << YAML::Value << name;
      out << YAML::Key << "on_floor" << YAML::Value << (k + 1 == poses.size());
      out << YAML::Key << "world_from_cube" << YAML::Value << YAML::Flow << YAML::BeginMap;
      EmitRigid(out, poses[k]);
      out << YAML::EndMap << YAML::EndMap;
    }
    out << YAML::EndSeq << YAML::EndMap;
    WriteYamlAtomically(dir / "calibration" / "cube_poses.yaml", out);
  }

  // The images, frames x cameras in parallel.
  const FramePattern pattern = FramePattern::Parse(scene.session().frame_pattern);
  // The middle frame; with a dropout, the middle of the dropout range, so that the picture shows it.
  int preview_frame = s.num_frames / 2;
  if (!s.disturbances.dropout.cameras.empty()) {
    const DropoutFrames dropout = DropoutFrameRange(s.disturbances.dropout, s.num_frames);
    if (dropout.end > dropout.begin) preview_frame = (dropout.begin + dropout.end - 1) / 2;
  }
  std::vector<ImageU8> preview(num_cameras);
  std::atomic<int> written{0};
  const int num_views = s.num_frames * num_cameras;
  Progress progress("simulate", num_views, run.progress);
  const auto start = std::chrono::steady_clock::now();
  ParallelFor(
      num_views, scene.num_threads(), [&] { return scene.NewWorkspace(); },
      [&](int task, std::unique_ptr<SessionScene::Workspace>& ws) {
        const int frame = task / num_cameras, c = task % num_cameras;
        RenderedView view;
        ImageU8 disturbed;
        DisturbanceReport report;
        scene.RenderView(c, frame, ws.get(), &view, &disturbed, &report);
        const std::string& name = rig.cameras[c].name;
        if (frame == preview_frame) preview[c] = disturbed;
        if (!scene.IsDropped(c, frame)) {
          const std::string file = pattern.Format(frame);
          if (s.outputs.images) {
            WriteImage(dir / name / file, disturbed);
            written.fetch_add(1);
          }
          if (s.outputs.truth_buffers) {
            const std::string stem = std::filesystem::path(file).stem().string();
            const std::filesystem::path truth_dir = dir / "truth" / name;
            WritePng(truth_dir / (stem + "_leg_mask.png"), view.leg_mask);
            WritePng(truth_dir / (stem + "_body_mask.png"), view.body_mask);
            WritePng(truth_dir / (stem + "_triangle_id.png"), IdImage(view.triangle_ids));
            WritePng(truth_dir / (stem + "_segment_id.png"), IdImage(view.segment_ids));
          }
        }
        progress.Advance();
      });
  progress.Finish();
  summary->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  summary->views_per_second = summary->seconds > 0 ? num_views / summary->seconds : 0.0;
  summary->images_written = written.load();
  if (s.outputs.preview) WritePng(dir / "preview.png", TileImages(preview, num_cameras >= 4 ? 2 : num_cameras));

  int dropped = 0;
  for (const SessionCamera& c : scene.session().cameras) dropped += static_cast<int>(c.dropped_frames.size());
  summary->dropped_frames = dropped;
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "program" << YAML::Value << VersionString();
  out << YAML::Key << "scenario" << YAML::Value << s.name;
  out << YAML::Key << "frames" << YAML::Value << s.num_frames;
  out << YAML::Key << "cameras" << YAML::Value << YAML::Flow << rig.CameraNames();
  out << YAML::Key << "images_written" << YAML::Value << summary->images_written;
  out << YAML::Key << "dropped_frames" << YAML::Value << dropped;
  out << YAML::Key << "subject_triangles" << YAML::Value << subject.num_triangles();
  out << YAML::Key << "drawn_triangles" << YAML::Value << body.num_triangles();
  out << YAML::Key << "calibration_views" << YAML::Value << (s.outputs.calibration ? s.calibration.num_views : 0);
  out << YAML::Key << "warnings" << YAML::Value << YAML::BeginSeq;
  for (const std::string& w : scene.warnings()) out << w;
  out << YAML::EndSeq << YAML::EndMap;
  WriteYamlAtomically(dir / "simulation.yaml", out);
}

}  // namespace

namespace {

constexpr const char* kTool = "legtrack-simulate";

// Sessions written before StagedOutputFolder marked its folders hold no marker file. Such a folder is
// taken for ours (and may be replaced with --overwrite) only when it is unmistakably a simulated
// session and nothing else: its simulation.yaml (which only this program writes; a recorded session
// has a session.yaml and a rig.yaml too, but no simulation.yaml) says legtrack wrote it, and every
// entry in it is one the simulator writes (its camera folders named in simulation.yaml). A user's
// file beside them makes it the user's folder, and it is refused as any other. Without this, every
// session simulated before would have to be deleted by hand before a rerun with --overwrite.
bool IsSessionOfAnEarlierVersion(const std::filesystem::path& dir) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(dir / "simulation.yaml", ec) ||
      !std::filesystem::is_regular_file(dir / "session.yaml", ec)) {
    return false;
  }
  std::set<std::string> known = {"scenario.yaml", "simulation.yaml", "session.yaml", "rig.yaml",
                                 "preview.png",   "truth",           "markers",      "calibration"};
  try {
    const YAML::Node summary = YAML::LoadFile((dir / "simulation.yaml").string());
    if (!summary.IsMap() || !summary["program"] || summary["program"].as<std::string>().rfind("legtrack ", 0) != 0 ||
        !summary["images_written"] || !summary["cameras"] || !summary["cameras"].IsSequence()) {
      return false;
    }
    for (const auto& camera : summary["cameras"]) known.insert(camera.as<std::string>());
  } catch (const YAML::Exception&) {
    return false;
  }
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (!known.count(entry.path().filename().string())) return false;
  }
  return !ec;
}

// The output folder's checks, before any work and without writing: not a file, writable, and when it
// exists and is not empty, a session of ours that --overwrite allows to replace.
void CheckSessionOutput(const std::filesystem::path& out_dir, const SimulateRunOptions& run) {
  if (out_dir.empty()) ThrowInputError("--out", "no output folder given");
  CheckOutputFolder(out_dir, "--out");
  std::error_code ec;
  if (!std::filesystem::exists(out_dir, ec) || std::filesystem::is_empty(out_dir, ec)) return;
  if (!IsOurOutputFolder(out_dir) && !IsSessionOfAnEarlierVersion(out_dir)) {
    ThrowInputError(out_dir.string(), "the output folder exists and holds files this program did not write",
                    "Choose another folder (nothing in it was changed; --overwrite replaces only a session "
                    "legtrack-simulate wrote)");
  }
  if (!run.overwrite) {
    ThrowInputError(out_dir.string(), "the output folder holds an earlier session",
                    "Choose another folder, or pass --overwrite to replace it");
  }
}

}  // namespace

SimulationSummary SimulateSession(const ScenarioOptions& scenario, const std::filesystem::path& out_dir,
                                  const SimulateRunOptions& run) {
  CheckSessionOutput(out_dir, run);
  // Everything that can fail on input fails here, before any file is written.
  const SessionScene scene(scenario);
  for (const std::string& w : scene.warnings()) LogWarning(w);

  SimulationSummary summary;
  summary.folder = out_dir;
  summary.num_frames = scene.scenario().num_frames;
  summary.num_cameras = static_cast<int>(scene.rig().cameras.size());
  summary.warnings = scene.warnings();
  // "<out>.partial", renamed to <out> when complete; removed on failure. An existing <out> is replaced
  // only when it is a session this program wrote (and --overwrite allows it).
  // An earlier version's session (see IsSessionOfAnEarlierVersion) counts as ours.
  StagedOutputFolder staged(out_dir, run.overwrite, kTool, IsSessionOfAnEarlierVersion);
  WriteSessionFiles(scene, staged.staging(), run, &summary);
  staged.Commit();
  return summary;
}

}  // namespace legtrack
