#include "track/track_stage.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "capture/session_io.h"
#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/image_file.h"
#include "core/log.h"
#include "core/option_fields.h"
#include "core/option_yaml.h"
#include "core/output_transaction.h"
#include "core/text.h"
#include "core/yaml_io.h"
#include "model/motion_io.h"
#include "track/overlay.h"
#include "track/track_inputs.h"

namespace legtrack {
namespace fs = std::filesystem;

void TrackRequest::Validate() const {
  auto fail = [](const char* field, const std::string& value, const char* rule) {
    ThrowInputError(std::string("TrackRequest.") + field + " = " + value, rule);
  };
  if (session.empty()) fail("session", "\"\"", "give the session folder (--session)");
  if (rig.empty()) fail("rig", "\"\"", "give the rig (--rig)");
  if (model.empty()) fail("model", "\"\"", "give the subject model (--model)");
  if (init.empty()) fail("init", "\"\"", "give the first frame's pose (--init)");
  if (out.empty()) fail("out", "\"\"", "give the output folder (--out)");
  if (stop_after < 0) fail("stop_after", std::to_string(stop_after), "must be >= 0 (0: to the end)");
  if (overlay_every < 0) fail("overlay_every", std::to_string(overlay_every), "must be >= 0 (0: no overlays)");
  tracker.Validate();
}

void VisitFields(TrackRequest& r, OptionVisitor& v) {
  v.Field({"session", "Session folder (session.yaml, one folder or video per camera)"}, &r.session);
  v.Field({"rig", "Rig YAML (legtrack-calibrate)"}, &r.rig);
  v.Field({"model", "Subject model YAML with its mesh"}, &r.model);
  v.Field({"prior", "Pose prior YAML (legtrack-convert / legtrack-prior)"}, &r.prior);
  v.Field({"init", "First pose: an angles CSV (row of the first tracked frame) or a pose YAML"}, &r.init);
  v.Field({"init_frame", "Row of the angles CSV by frame number (-1: the first tracked frame's)"}, &r.init_frame);
  v.Field({"init_time", "... or by time, seconds (< 0: unused)"}, &r.init_time);
  v.Field({"out", "Output folder"}, &r.out);
  v.Field({"frames", "Session frames A:B (inclusive), A: or :B; empty: all"}, &r.frames);
  v.Field({"cameras", "Cameras to track with (names); empty: all of the session's"}, &r.cameras);
  v.Field({"overwrite", "Replace an earlier run's output folder"}, &r.overwrite);
  v.Field({"resume", "Continue an interrupted run from its last complete frame"}, &r.resume);
  v.Field({"stop_after", "Stop after this many frames, resumable with --resume (0: to the end)"}, &r.stop_after);
  v.Field({"overlay_every", "Overlay pictures every N-th frame (0: none)"}, &r.overlay_every);
  v.Field({"overlay_video", "Write one overlay video per camera"}, &r.overlay_video);
  v.Section({"tracker", "Tracker options", "--"}, [&] { VisitFields(r.tracker, v); });
}

std::string TrackSummary::BriefReport() const {
  std::ostringstream s;
  s << CountOf(frames, "frame") << " tracked";
  if (resumed_frames > 0) s << " (" << resumed_frames << " taken over from the interrupted run)";
  s << ", " << CountOf(lost_frames, "lost frame") << ", " << CountOf(swap_frames, "suspected leg swap");
  if (swap_corrections > 0) s << " (" << swap_corrections << " corrected)";
  s    << ", mean confidence " << FormatDouble(std::round(mean_confidence * 1000.0) / 1000.0) << ", "
    << FormatDouble(std::round(frames_per_second * 100.0) / 100.0) << " frames/s";
  return s.str();
}

namespace {

// The per-frame table: diagnostics.csv's columns, and the journal's (the 18 pose parameters first).
class FrameTable {
 public:
  explicit FrameTable(const std::vector<std::string>& cameras) {
    header_ = {"frame", "time", "rounds", "settled", "solver_iterations", "correspondences", "cameras_used",
               "confidence", "lost", "distrusted_cameras", "swap_suspected", "swap_rechecked", "swap_corrected", "edge_support", "swap_edge_support", "prior_weight", "prior_pull",
               "prior_log_density", "rms_mm", "joints_at_limits", "seconds_render", "seconds_segmentation",
               "seconds_matching", "seconds_solve", "seconds_total"};
    for (const std::string& c : cameras) {
      for (const char* k : {"_used", "_matched", "_outliers", "_no_crossing", "_confidence", "_energy", "_distrusted",
                            "_energy_ratio"}) {
        header_.push_back(c + k);
      }
    }
  }
  const std::vector<std::string>& header() const { return header_; }
  // The index of a column of header().
  size_t Column(const std::string& name) const {
    const auto it = std::find(header_.begin(), header_.end(), name);
    LEGTRACK_CHECK(it != header_.end()) << "no diagnostics column " << name;
    return static_cast<size_t>(it - header_.begin());
  }

  std::vector<double> Row(int frame, double time, const FrameResult& r) const {
    std::vector<double> row = {double(frame), time, double(r.rounds), double(r.settled),
                               double(r.solver_iterations), double(r.correspondences), double(r.cameras_used),
                               r.confidence, double(r.lost), double(r.distrusted_cameras), double(r.swap_suspected),
                               double(r.swap_rechecked), double(r.swap_corrected), r.edge_support, r.swap_edge_support,
                               r.solve.prior_weight, r.solve.prior_pull, r.solve.prior_log_density,
                               r.solve.rms_distance * 1000.0, double(r.solve.joints_held_at_limits),
                               r.timing.render, r.timing.segmentation, r.timing.matching, r.timing.solve,
                               r.timing.total};
    for (const CameraFrameResult& c : r.cameras) {
      row.insert(row.end(), {double(c.used), double(c.matching.matched), double(c.matching.outliers + c.matching.wrong_direction),
                             double(c.matching.no_crossing), c.confidence, c.segmentation_energy, double(c.distrusted),
                             c.energy_ratio});
    }
    return row;
  }

 private:
  std::vector<std::string> header_;
};

// The journal's columns: the 18 pose parameters, diagnostics.csv's, then the tracker's check state
// (Tracker::CheckState, "state_" before each name).
std::vector<std::string> JournalHeader(const FrameTable& table, const std::vector<std::string>& state_names) {
  std::vector<std::string> h;
  for (const auto& n : kRootParameterNames) h.emplace_back(n);
  for (const auto& n : kJointNames) h.emplace_back(n);
  h.insert(h.end(), table.header().begin(), table.header().end());
  for (const std::string& n : state_names) h.push_back("state_" + n);
  return h;
}

std::string CsvLine(const std::vector<double>& values) {
  std::string line;
  for (size_t i = 0; i < values.size(); ++i) {
    if (i > 0) line += ',';
    line += FormatDouble(values[i]);
  }
  return line + "\n";
}

// What a run has tracked so far (restored from the journal on resume).
struct RunState {
  Motion motion;
  std::vector<std::vector<double>> diagnostics;
  std::vector<std::string> warnings;
  std::vector<double> check_state;  // the tracker's, after the last frame
  int resumed = 0;
};

// Restores `state` from an interrupted run's journal (complete lines only). Returns the number of
// frames restored.
int RestoreJournal(const fs::path& journal, const FrameTable& table, const std::vector<std::string>& state_names,
                   RunState* state) {
  std::error_code ec;
  if (!fs::exists(journal, ec)) return 0;
  std::string text = ReadFileToString(journal);
  const size_t end = text.rfind('\n');
  text.resize(end == std::string::npos ? 0 : end + 1);  // a line cut by the kill is dropped
  const CsvTable t = ParseNumericCsv(text, journal);
  if (t.header != JournalHeader(table, state_names)) {
    ThrowInputError(journal.string(), "the interrupted run tracked other cameras or an older layout",
                    "Run without --resume (the interrupted run is then discarded)");
  }
  for (const std::vector<double>& row : t.rows) {
    PoseParameters p;
    for (int i = 0; i < kNumPoseParameters; ++i) p(i) = row[i];
    state->motion.poses.push_back(LegPose::FromParameters(p));
    state->motion.times.push_back(row[kNumPoseParameters + 1]);
    const auto state_begin = row.begin() + kNumPoseParameters + table.header().size();
    state->diagnostics.emplace_back(row.begin() + kNumPoseParameters, state_begin);
    state->check_state.assign(state_begin, row.end());
  }
  return static_cast<int>(t.rows.size());
}

void EmitSummary(const TrackRequest& request, const TrackInputs& in, const TrackSummary& s, YAML::Emitter* out) {
  YAML::Emitter& y = *out;
  y << YAML::BeginMap;
  y << YAML::Key << "program" << YAML::Value << VersionString();
  y << YAML::Key << "request" << YAML::Value << YAML::BeginMap;
  EmitOptions(y, request);
  y << YAML::EndMap;
  y << YAML::Key << "initial_pose" << YAML::Value << in.initial_pose_source;
  y << YAML::Key << "cameras" << YAML::Value << YAML::Flow << in.camera_names;
  y << YAML::Key << "prior" << YAML::Value << (in.prior ? request.prior.string() : std::string("none"));
  y << YAML::Key << "summary" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "frames" << YAML::Value << s.frames;
  y << YAML::Key << "resumed_frames" << YAML::Value << s.resumed_frames;
  y << YAML::Key << "lost_frames" << YAML::Value << s.lost_frames;
  y << YAML::Key << "suspected_swaps" << YAML::Value << s.swap_frames;
  y << YAML::Key << "corrected_swaps" << YAML::Value << s.swap_corrections;
  y << YAML::Key << "settled_frames" << YAML::Value << s.settled_frames;
  y << YAML::Key << "mean_confidence" << YAML::Value << YamlNumber(s.mean_confidence);
  y << YAML::Key << "frames_per_second" << YAML::Value << YamlNumber(s.frames_per_second);
  y << YAML::Key << "mean_seconds_per_frame" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "render" << YAML::Value << YamlNumber(s.mean_timing.render);
  y << YAML::Key << "segmentation" << YAML::Value << YamlNumber(s.mean_timing.segmentation);
  y << YAML::Key << "matching" << YAML::Value << YamlNumber(s.mean_timing.matching);
  y << YAML::Key << "solve" << YAML::Value << YamlNumber(s.mean_timing.solve);
  y << YAML::Key << "total" << YAML::Value << YamlNumber(s.mean_timing.total);
  y << YAML::EndMap << YAML::EndMap << YAML::EndMap;
}

// One frame's warnings: cameras left out, lost, swapped.
void FrameWarnings(int frame, const FrameResult& r, const std::vector<std::string>& cameras,
                   std::vector<std::string>* warnings) {
  for (size_t c = 0; c < r.cameras.size(); ++c) {
    const CameraFrameResult& cam = r.cameras[c];
    if (!cam.used) {
      warnings->push_back("frame " + std::to_string(frame) + ": " + cameras[c] + " left out (" + cam.note + ")");
    } else if (cam.distrusted) {
      warnings->push_back("frame " + std::to_string(frame) + ": " + cameras[c] + " distrusted (" + cam.note + ")");
    }
  }
  if (r.lost) {
    warnings->push_back("frame " + std::to_string(frame) + ": track may be lost (confidence " +
                        FormatDouble(std::round(r.confidence * 100) / 100) + ", " +
                        CountOf(r.distrusted_cameras, "camera") + " distrusted, " + CountOf(r.cameras_used, "camera") +
                        " used)");
  }
  if (r.swap_corrected) {
    warnings->push_back("frame " + std::to_string(frame) + ": the legs had swapped and were exchanged back (the image supports " +
                        FormatDouble(std::round(r.edge_support * 100)) + "% of the exchanged pose's edges, " +
                        FormatDouble(std::round(r.swap_edge_support * 100)) + "% of the swapped one's)");
  } else if (r.swap_suspected) {
    warnings->push_back("frame " + std::to_string(frame) + ": the legs may have swapped (the image supports " +
                        FormatDouble(std::round(r.swap_edge_support * 100)) + "% of the swapped pose's edges, " +
                        FormatDouble(std::round(r.edge_support * 100)) + "% of the tracked pose's)");
  }
}

class TrackRun {
 public:
  TrackRun(const TrackRequest& request, TrackInputs& in, const fs::path& staging)
      : request_(request), in_(in), staging_(staging), table_(in.camera_names),
        tracker_(*in.model, in.rig, in.prior ? &*in.prior : nullptr, request.tracker),
        loader_(*in.session, ColorMode::kBgr, &in.rig), images_(in.rig.cameras.size()),
        pointers_(in.rig.cameras.size()), videos_(in.rig.cameras.size()) {}

  TrackSummary Run() {
    const fs::path journal = staging_ / "journal.csv";
    state_.motion.sample_rate = in_.session->config().frame_rate;
    state_.motion.first_frame = in_.ticks.front();
    state_.resumed = request_.resume ? RestoreJournal(journal, table_, tracker_.CheckStateNames(), &state_) : 0;
    StartTracker();
    OpenJournal(journal);
    if (request_.overlay_every > 0 || request_.overlay_video) fs::create_directories(staging_ / "overlays");
    Progress progress("track", static_cast<int64_t>(in_.ticks.size()), request_.progress);
    progress.Advance(state_.resumed);
    const auto start = std::chrono::steady_clock::now();
    FrameTiming timing;
    for (size_t k = state_.resumed; k < in_.ticks.size(); ++k) {
      if (request_.stop_after > 0 && static_cast<int>(k) - state_.resumed == request_.stop_after) {
        stopped_ = true;
        break;
      }
      const FrameResult r = TrackTick(k);
      timing.render += r.timing.render, timing.segmentation += r.timing.segmentation;
      timing.matching += r.timing.matching, timing.solve += r.timing.solve, timing.total += r.timing.total;
      progress.Advance();
    }
    progress.Finish();
    for (OverlayVideo& v : videos_) v.Close();
    journal_.close();
    return Summarize(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), timing);
  }

  const RunState& state() const { return state_; }
  bool stopped() const { return stopped_; }
  const FrameTable& table() const { return table_; }

 private:
  void StartTracker() {
    if (state_.resumed == 0) {
      tracker_.Reset(in_.initial_pose);
      return;
    }
    // The last two restored poses give the pose and the velocity to go on from.
    const auto& poses = state_.motion.poses;
    if (poses.size() >= 2) {
      tracker_.Continue(poses[poses.size() - 2], poses.back());
    } else {
      tracker_.Reset(poses.back());
    }
    tracker_.SetPelvisReference(in_.initial_pose);  // as in the run that was interrupted
    // The checks' running levels after the last restored frame, and no velocity across a corrected
    // swap, as the uninterrupted run had them.
    const std::vector<double>& last_row = state_.diagnostics.back();
    if (last_row[table_.Column("swap_corrected")] > 0.0) tracker_.Continue(poses.back(), poses.back());
    tracker_.RestoreCheckState(state_.check_state);
  }

  void OpenJournal(const fs::path& journal) {
    const bool fresh = state_.resumed == 0;
    journal_.open(journal, fresh ? std::ios::trunc : std::ios::app);
    if (!journal_) ThrowInputError(journal.string(), "cannot be written", "Check the disk space and permissions");
    if (fresh) {
      std::string header;
      for (const std::string& h : JournalHeader(table_, tracker_.CheckStateNames())) header += (header.empty() ? "" : ",") + h;
      journal_ << header << "\n";
    }
  }

  FrameResult TrackTick(size_t k) {
    const MatchedFrame match = in_.Match(k);
    for (size_t c = 0; c < images_.size(); ++c) {
      const int frame = match.frames.empty() ? -1 : match.frames[in_.session_camera[c]];
      pointers_[c] = nullptr;
      if (frame < 0) continue;
      loader_.LoadInto(in_.camera_names[c], frame, &images_[c]);
      pointers_[c] = &images_[c];
    }
    const FrameResult r = tracker_.Track(pointers_);
    state_.motion.poses.push_back(r.pose);
    state_.motion.times.push_back(match.time);
    const std::vector<double> row = table_.Row(match.tick, match.time, r);
    state_.diagnostics.push_back(row);
    FrameWarnings(match.tick, r, in_.camera_names, &state_.warnings);
    WriteOverlays(k, match, r);
    const PoseParameters p = r.pose.ToParameters();
    std::vector<double> journal_row(p.data(), p.data() + kNumPoseParameters);
    journal_row.insert(journal_row.end(), row.begin(), row.end());
    for (double v : tracker_.CheckState()) journal_row.push_back(v);
    journal_ << CsvLine(journal_row) << std::flush;
    if (!journal_) ThrowInputError((staging_ / "journal.csv").string(), "cannot be written (disk full?)");
    return r;
  }

  void WriteOverlays(size_t k, const MatchedFrame& match, const FrameResult& r) {
    const bool picture = request_.overlay_every > 0 && k % request_.overlay_every == 0;
    if (!picture && !request_.overlay_video) return;
    for (size_t c = 0; c < images_.size(); ++c) {
      if (pointers_[c] == nullptr) continue;
      const CameraFrameResult& cam = r.cameras[c];
      char caption[160];
      std::snprintf(caption, sizeof caption, "%s frame %d  conf %.2f  %d matched, %d rejected%s", in_.camera_names[c].c_str(),
                    match.tick, cam.confidence, cam.matching.matched, cam.matching.rejected(),
                    !cam.used ? "  (left out)" : cam.distrusted ? "  (distrusted)" : "");
      DrawOverlay(images_[c], tracker_.view(static_cast<int>(c)), tracker_.phi(static_cast<int>(c)),
                  tracker_.matched_pixels(static_cast<int>(c)), caption, cam.confidence, &overlay_);
      if (picture) {
        char name[32];
        std::snprintf(name, sizeof name, "%06d.png", match.tick);
        const fs::path dir = staging_ / "overlays" / in_.camera_names[c];
        fs::create_directories(dir);
        WritePng(dir / name, overlay_);
      }
      if (request_.overlay_video) {
        if (!videos_[c].is_open()) {
          videos_[c].Open(staging_ / "overlays" / (in_.camera_names[c] + ".mp4"), overlay_.width, overlay_.height,
                          in_.session->config().frame_rate);
        }
        videos_[c].Write(overlay_);
      }
    }
  }

  TrackSummary Summarize(double seconds, const FrameTiming& timing) const {
    TrackSummary s;
    s.frames = static_cast<int>(state_.motion.NumFrames());
    s.resumed_frames = state_.resumed;
    const size_t confidence = table_.Column("confidence"), lost = table_.Column("lost"),
                 swap = table_.Column("swap_suspected"), corrected = table_.Column("swap_corrected"),
                 settled = table_.Column("settled");
    for (const auto& row : state_.diagnostics) {
      s.mean_confidence += row[confidence] / std::max(1, s.frames);
      s.lost_frames += row[lost] > 0;
      s.swap_frames += row[swap] > 0;
      s.swap_corrections += row[corrected] > 0;
      s.settled_frames += row[settled] > 0;
    }
    const int tracked = s.frames - s.resumed_frames;
    s.seconds = seconds;
    s.frames_per_second = seconds > 0 ? tracked / seconds : 0.0;
    if (tracked > 0) {
      s.mean_timing = {timing.render / tracked, timing.segmentation / tracked, timing.matching / tracked,
                       timing.solve / tracked, timing.total / tracked};
    }
    s.warnings = in_.warnings;
    s.warnings.insert(s.warnings.end(), state_.warnings.begin(), state_.warnings.end());
    return s;
  }

  const TrackRequest& request_;
  TrackInputs& in_;
  fs::path staging_;
  FrameTable table_;
  Tracker tracker_;
  SessionFrameLoader loader_;
  std::vector<ImageU8> images_;
  std::vector<const ImageU8*> pointers_;
  std::vector<OverlayVideo> videos_;
  ImageU8 overlay_;
  std::ofstream journal_;
  RunState state_;
  bool stopped_ = false;
};

void WriteResults(const TrackRequest& request, const TrackInputs& in, const TrackRun& run, const TrackSummary& s,
                  const fs::path& staging) {
  WriteMotionCsv(staging / "angles.csv", run.state().motion);
  WriteMotionMot(staging / "angles.mot", run.state().motion, "legtrack-track");
  WriteNumericCsv(staging / "diagnostics.csv", run.table().header(), run.state().diagnostics);
  std::string warnings;
  for (const std::string& w : s.warnings) warnings += w + "\n";
  WriteFileAtomically(staging / "warnings.txt", warnings);
  YAML::Emitter y;
  EmitSummary(request, in, s, &y);
  WriteYamlAtomically(staging / "track.yaml", y);
}

}  // namespace

TrackSummary RunTrack(const TrackRequest& request) {
  TrackInputs in = ReadTrackInputs(request);
  for (const std::string& w : in.warnings) LogWarning(w);
  StagedOutputFolder folder(request.out, request.overwrite, "legtrack-track", {}, request.resume);
  TrackRun run(request, in, folder.staging());
  TrackSummary summary = run.Run();
  summary.out = request.out;
  if (run.stopped()) {
    summary.stopped = true;
    folder.LeaveForResume();
    return summary;
  }
  {
    OutputTransaction transaction;
    WriteResults(request, in, run, summary, folder.staging());
    transaction.Commit();
  }
  fs::remove(folder.staging() / "journal.csv");
  folder.Commit();
  return summary;
}

}  // namespace legtrack
