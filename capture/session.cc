#include "capture/session.h"

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <system_error>

#include "core/atomic_file.h"
#include "core/enum_names.h"
#include "core/text.h"
#include "core/yaml_io.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;

constexpr const char* kVideoExtensions[] = {".mp4", ".avi", ".mkv"};

std::string Quote(const std::string& text) { return "'" + text + "'"; }

std::string CheckCameraName(const std::string& name) {
  if (name.empty()) return "a camera name is empty";
  if (name.find('/') != std::string::npos || name.find('\\') != std::string::npos) {
    return "camera name '" + name + "' contains a path separator (names are folder names)";
  }
  if (name == "." || name == "..") return "camera name '" + name + "' is not a folder name";
  return "";
}

std::string CheckDropped(const std::vector<int>& dropped, int first_frame) {
  for (size_t i = 0; i < dropped.size(); ++i) {
    if (dropped[i] < first_frame) {
      return "dropped frame " + std::to_string(dropped[i]) + " is below first_frame " + std::to_string(first_frame);
    }
    if (i > 0 && dropped[i] <= dropped[i - 1]) {
      return dropped[i] == dropped[i - 1] ? "dropped frame " + std::to_string(dropped[i]) + " is listed twice"
                                          : "dropped frames are not in ascending order";
    }
  }
  return "";
}

bool IsRegularOrLink(const fs::directory_entry& entry) {
  std::error_code ec;
  return entry.is_regular_file(ec) || entry.is_symlink(ec);
}

}  // namespace

// ---------------------------------------------------------------------------------------------------
// FramePattern

FramePattern FramePattern::Parse(const std::string& pattern, const std::string& where) {
  const std::string syntax_hint =
      "Write the frame number as {frame} or zero-padded as {frame:06d}, e.g. \"{frame:06d}.png\"";
  FramePattern result;
  result.text_ = pattern;
  const size_t open = pattern.find('{');
  if (open == std::string::npos) {
    ThrowInputError(where, "frame pattern '" + pattern + "' has no {frame} placeholder", syntax_hint);
  }
  const size_t close = pattern.find('}', open);
  if (close == std::string::npos) {
    ThrowInputError(where, "frame pattern '" + pattern + "' has an unclosed '{'", syntax_hint);
  }
  const std::string spec = pattern.substr(open + 1, close - open - 1);
  if (spec == "frame") {
    result.width_ = 0;
  } else {
    // frame:0Nd with 1 <= N <= 9.
    const std::string head = "frame:0";
    bool ok = spec.size() == head.size() + 2 && spec.compare(0, head.size(), head) == 0 && spec.back() == 'd' &&
              spec[head.size()] >= '1' && spec[head.size()] <= '9';
    if (!ok) {
      ThrowInputError(where, "frame pattern '" + pattern + "': unknown placeholder '{" + spec + "}'", syntax_hint);
    }
    result.width_ = spec[head.size()] - '0';
  }
  result.prefix_ = pattern.substr(0, open);
  result.suffix_ = pattern.substr(close + 1);
  for (const std::string* literal : {&result.prefix_, &result.suffix_}) {
    for (char c : *literal) {
      if (c == '{' || c == '}') {
        ThrowInputError(where, "frame pattern '" + pattern + "' has more than one placeholder or a stray brace",
                        syntax_hint);
      }
      if (c == '/' || c == '\\') {
        ThrowInputError(where, "frame pattern '" + pattern + "' contains a path separator",
                        "The pattern names a file inside <session>/<camera_name>/; sub-folders are not supported");
      }
    }
  }
  return result;
}

std::string FramePattern::Format(int frame) const {
  LEGTRACK_CHECK(frame >= 0) << "negative frame number " << frame;
  std::string digits = std::to_string(frame);
  if (static_cast<int>(digits.size()) < width_) digits.insert(0, width_ - digits.size(), '0');
  return prefix_ + digits + suffix_;
}

int FramePattern::Match(const std::string& file_name) const {
  if (file_name.size() <= prefix_.size() + suffix_.size()) return -1;
  if (file_name.compare(0, prefix_.size(), prefix_) != 0) return -1;
  if (file_name.compare(file_name.size() - suffix_.size(), suffix_.size(), suffix_) != 0) return -1;
  const char* begin = file_name.data() + prefix_.size();
  const char* end = file_name.data() + file_name.size() - suffix_.size();
  for (const char* p = begin; p != end; ++p) {
    if (*p < '0' || *p > '9') return -1;
  }
  int frame = 0;
  const auto result = std::from_chars(begin, end, frame);
  if (result.ec != std::errc() || result.ptr != end) return -1;  // e.g. out of int range
  // Only the canonical spelling: no extra leading zeros, padding as the pattern writes it.
  if (Format(frame) != file_name) return -1;
  return frame;
}

// ---------------------------------------------------------------------------------------------------
// SessionConfig

const SessionCamera* SessionConfig::Find(const std::string& name) const {
  for (const SessionCamera& camera : cameras) {
    if (camera.name == name) return &camera;
  }
  return nullptr;
}

std::string SessionConfig::Validate() const {
  if (!(frame_rate > 0.0) || !std::isfinite(frame_rate)) {
    return "frame_rate must be a finite number > 0 (Hz), got " + YamlNumber(frame_rate);
  }
  try {
    FramePattern::Parse(frame_pattern);
  } catch (const InputError& e) {
    return e.what();
  }
  if (!std::isfinite(start_time)) return "start_time must be finite";
  if (first_frame < 0) return "first_frame must be >= 0, got " + std::to_string(first_frame);
  if (num_frames == 0 || num_frames < -1) {
    return "num_frames must be > 0 (or absent), got " + std::to_string(num_frames);
  }
  if (cameras.empty()) return "the session has no cameras";
  std::set<std::string> names;
  for (const SessionCamera& camera : cameras) {
    std::string problem = CheckCameraName(camera.name);
    if (!problem.empty()) return problem;
    if (!names.insert(camera.name).second) return "duplicate camera name '" + camera.name + "'";
    if (!std::isfinite(camera.time_offset)) return "camera '" + camera.name + "': time_offset must be finite";
    problem = CheckDropped(camera.dropped_frames, first_frame);
    if (!problem.empty()) return "camera '" + camera.name + "': " + problem;
  }
  return "";
}

namespace {

SessionConfig ReadSessionConfigFromFile(const YamlFile& file) {
  const YamlMap root = file.RootMap();
  SessionConfig config;
  config.frame_rate = root.Get<double>("frame_rate");
  if (!(config.frame_rate > 0.0) || !std::isfinite(config.frame_rate)) {
    root.Fail("frame_rate", "frame_rate must be a finite number > 0, got " + YamlNumber(config.frame_rate),
              "It is the cameras' frame rate in Hz, e.g. 60");
  }
  config.frame_pattern = root.Get<std::string>("frame_pattern");
  FramePattern::Parse(config.frame_pattern, root.Where("frame_pattern"));
  config.start_time = root.GetOr<double>("start_time", 0.0);
  if (!std::isfinite(config.start_time)) root.Fail("start_time", "start_time must be finite (seconds)");
  config.first_frame = root.GetOr<int>("first_frame", 0);
  if (config.first_frame < 0) {
    root.Fail("first_frame", "first_frame must be >= 0, got " + std::to_string(config.first_frame));
  }
  config.num_frames = root.GetOr<int>("num_frames", -1);
  if (root.Has("num_frames") && config.num_frames <= 0) {
    root.Fail("num_frames", "num_frames must be > 0, got " + std::to_string(config.num_frames),
              "Leave it out to take the frame range from the files on disk");
  }

  const std::vector<YamlMap> entries = root.MapList("cameras");
  if (entries.empty()) root.Fail("cameras", "the camera list is empty", "List every camera of the session");
  std::map<std::string, std::string> first_seen;
  for (const YamlMap& entry : entries) {
    SessionCamera camera;
    camera.name = entry.Get<std::string>("name");
    camera.where = entry.Where("name");
    const std::string name_problem = CheckCameraName(camera.name);
    if (!name_problem.empty()) entry.Fail("name", name_problem, "Use the camera's name in rig.yaml");
    const auto [it, inserted] = first_seen.emplace(camera.name, camera.where);
    if (!inserted) {
      entry.Fail("name", "camera '" + camera.name + "' is listed twice (first at " + it->second + ")",
                 "List each camera once");
    }
    camera.time_offset = entry.GetOr<double>("time_offset", 0.0);
    if (!std::isfinite(camera.time_offset)) entry.Fail("time_offset", "time_offset must be finite (seconds)");
    camera.dropped_frames = entry.GetOr<std::vector<int>>("dropped_frames", {});
    std::sort(camera.dropped_frames.begin(), camera.dropped_frames.end());
    const std::string dropped_problem = CheckDropped(camera.dropped_frames, config.first_frame);
    if (!dropped_problem.empty()) {
      entry.Fail("dropped_frames", dropped_problem, "List each frame number the camera did not record once");
    }
    camera.video = entry.GetOr<std::string>("video", "");
    if (entry.Has("video") && camera.video.empty()) {
      entry.Fail("video", "the video file name is empty", "Name the file (relative to the session folder) or drop the key");
    }
    entry.Finish();
    config.cameras.push_back(std::move(camera));
  }
  root.Finish();
  const std::string problem = config.Validate();
  if (!problem.empty()) ThrowInputError(file.name(), problem);
  return config;
}

}  // namespace

SessionConfig ReadSessionConfig(const std::filesystem::path& path) {
  return ReadSessionConfigFromFile(YamlFile::Load(path));
}

SessionConfig ParseSessionConfig(const std::string& text, const std::string& name) {
  return ReadSessionConfigFromFile(YamlFile::Parse(text, name));
}

std::string SessionConfigToYaml(const SessionConfig& config) {
  const std::string problem = config.Validate();
  LEGTRACK_CHECK(problem.empty()) << "writing an invalid session config: " << problem;
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "frame_rate" << YAML::Value << YamlNumber(config.frame_rate);
  out << YAML::Key << "frame_pattern" << YAML::Value << YAML::DoubleQuoted << config.frame_pattern;
  out << YAML::Key << "start_time" << YAML::Value << YamlNumber(config.start_time);
  out << YAML::Key << "first_frame" << YAML::Value << config.first_frame;
  if (config.num_frames > 0) out << YAML::Key << "num_frames" << YAML::Value << config.num_frames;
  out << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const SessionCamera& camera : config.cameras) {
    out << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << camera.name;
    out << YAML::Key << "time_offset" << YAML::Value << YamlNumber(camera.time_offset);
    out << YAML::Key << "dropped_frames" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int frame : camera.dropped_frames) out << frame;
    out << YAML::EndSeq;
    if (!camera.video.empty()) out << YAML::Key << "video" << YAML::Value << camera.video;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::EndMap;
  LEGTRACK_CHECK(out.good()) << "YAML emitter: " << out.GetLastError();
  return std::string(out.c_str()) + "\n";
}

void WriteSessionConfig(const std::filesystem::path& path, const SessionConfig& config) {
  WriteFileAtomically(path, SessionConfigToYaml(config));
}

std::vector<std::string> CheckSessionCameras(const SessionConfig& config, const Rig& rig,
                                             const std::string& rig_name) {
  const std::string rig_names = Join(rig.CameraNames());
  for (const SessionCamera& camera : config.cameras) {
    if (rig.Find(camera.name) == nullptr) {
      ThrowInputError(camera.where.empty() ? "session" : camera.where,
                      "camera '" + camera.name + "' of the session is not in " + rig_name + " (cameras there: " +
                          rig_names + ")",
                      "Rename the camera to match the rig, add its calibration to " + rig_name +
                          ", or remove it from the session");
    }
  }
  std::vector<std::string> warnings;
  for (const Camera& camera : rig.cameras) {
    if (config.Find(camera.name) == nullptr) {
      warnings.push_back("camera '" + camera.name + "' of " + rig_name +
                         " is not in the session: it is not used (add it to session.yaml if it recorded)");
    }
  }
  return warnings;
}

// ---------------------------------------------------------------------------------------------------
// Index

namespace {
constexpr EnumName<FrameSourceKind> kFrameSourceKindNames[] = {{FrameSourceKind::kImages, "images"},
                                                               {FrameSourceKind::kVideo, "video"}};
}  // namespace

const char* FrameSourceKindToString(FrameSourceKind kind) { return EnumToName(kFrameSourceKindNames, kind); }

FrameSourceKind StringToFrameSourceKind(const std::string& name, const std::string& where) {
  return EnumFromName(kFrameSourceKindNames, name, where, "frame source kind");
}

bool CameraFrames::HasFrame(int frame) const { return std::binary_search(present.begin(), present.end(), frame); }

int MatchedFrame::NumCameras() const {
  return static_cast<int>(std::count_if(frames.begin(), frames.end(), [](int f) { return f >= 0; }));
}

void SessionIndexOptions::Validate() const {
  if (!(match_tolerance > 0.0 && match_tolerance <= 0.5)) {
    ThrowInputError("SessionIndexOptions.match_tolerance = " + YamlNumber(match_tolerance),
                    "must be in (0, 0.5] frame intervals");
  }
}

std::string FormatFrameRanges(const std::vector<int>& frames, int max_items) {
  std::string out;
  int items = 0;
  size_t i = 0;
  while (i < frames.size()) {
    size_t j = i;
    while (j + 1 < frames.size() && frames[j + 1] == frames[j] + 1) ++j;
    if (items == max_items) {
      size_t remaining_ranges = 0;
      for (size_t k = i; k < frames.size(); ++k) {
        if (k == i || frames[k] != frames[k - 1] + 1) ++remaining_ranges;
      }
      out += ", ... (" + std::to_string(frames.size() - i) + " more frames in " + std::to_string(remaining_ranges) +
             " ranges)";
      return out;
    }
    if (!out.empty()) out += ", ";
    out += std::to_string(frames[i]);
    if (j > i) {
      out += '-';
      out += std::to_string(frames[j]);
    }
    ++items;
    i = j + 1;
  }
  return out;
}

std::string SessionSummary::BriefReport() const {
  std::ostringstream out;
  const int expected = last_frame >= first_frame ? last_frame - first_frame + 1 : 0;
  out << "session: frames " << first_frame << "-" << last_frame << " (" << expected << "), "
      << CountOf(cameras.size(), "camera") << ", " << ticks_all_cameras << " of " << num_ticks << " ticks with every camera";
  if (!warnings.empty()) out << ", " << CountOf(warnings.size(), "warning");
  return out.str();
}

std::string SessionSummary::FullReport() const {
  std::ostringstream out;
  out << BriefReport() << "\n";
  for (const SessionCameraSummary& camera : cameras) {
    out << "  " << camera.name << " (" << FrameSourceKindToString(camera.source) << "): " << camera.present
        << " of " << CountOf(camera.expected, "frame") << " present, " << camera.dropped << " dropped, " << camera.missing
        << " missing, in " << CountOf(camera.matched, "tick") << "\n";
  }
  for (const std::string& warning : warnings) out << "warning: " << warning << "\n";
  return out.str();
}

const CameraFrames& ImageSession::camera(const std::string& name) const {
  const int index = CameraIndex(name);
  if (index < 0) {
    const std::string names = Join(cameras_, ", ", [](const CameraFrames& c) { return c.name; });
    ThrowInputError(folder_.string(), "the session has no camera '" + name + "' (cameras: " + names + ")");
  }
  return cameras_[index];
}

int ImageSession::CameraIndex(const std::string& name) const {
  for (size_t i = 0; i < cameras_.size(); ++i) {
    if (cameras_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::filesystem::path ImageSession::FramePath(const std::string& camera_name, int frame) const {
  const CameraFrames& frames = camera(camera_name);
  LEGTRACK_CHECK(frames.source == FrameSourceKind::kImages) << "FramePath of video camera " << camera_name;
  return frames.location / pattern_.Format(frame);
}

std::vector<std::string> ImageSession::CheckAgainstRig(const Rig& rig, const std::string& rig_name) const {
  return CheckSessionCameras(config_, rig, rig_name);
}

ImageSession ImageSession::Open(const std::filesystem::path& folder, const SessionIndexOptions& options) {
  const fs::path file = folder / "session.yaml";
  std::error_code ec;
  if (!fs::exists(file, ec)) {
    ThrowInputError(file.string(), "no session.yaml in the session folder",
                    "A session folder holds session.yaml and one image folder or video per camera");
  }
  return Index(folder, ReadSessionConfig(file), options);
}

ImageSession ImageSession::Index(const std::filesystem::path& folder, SessionConfig config,
                                 const SessionIndexOptions& options) {
  const std::string config_problem = config.Validate();
  if (!config_problem.empty()) ThrowInputError((folder / "session.yaml").string(), config_problem);
  options.Validate();

  ImageSession session;
  session.folder_ = folder;
  session.config_ = std::move(config);
  session.pattern_ = FramePattern::Parse(session.config_.frame_pattern);
  const SessionConfig& cfg = session.config_;
  std::vector<std::string>& warnings = session.summary_.warnings;

  // 1. What each camera has on disk.
  for (const SessionCamera& entry : cfg.cameras) {
    CameraFrames frames;
    frames.name = entry.name;
    const std::string where = entry.where.empty() ? (folder / "session.yaml").string() : entry.where;
    const fs::path image_folder = folder / entry.name;
    std::error_code ec;
    const bool has_folder = fs::is_directory(image_folder, ec);
    fs::path video;
    if (!entry.video.empty()) {
      video = folder / entry.video;
      if (!fs::is_regular_file(video, ec)) {
        ThrowInputError(where, "camera '" + entry.name + "': its video " + video.string() + " does not exist",
                        "Fix the 'video' entry (it is relative to the session folder)");
      }
    } else if (!has_folder) {
      for (const char* extension : kVideoExtensions) {
        const fs::path candidate = folder / (entry.name + extension);
        if (fs::is_regular_file(candidate, ec)) {
          video = candidate;
          break;
        }
      }
    } else {
      for (const char* extension : kVideoExtensions) {
        const fs::path candidate = folder / (entry.name + extension);
        if (fs::is_regular_file(candidate, ec)) {
          warnings.push_back("camera '" + entry.name + "': both the image folder " + image_folder.string() +
                             " and the video " + candidate.string() +
                             " exist; the images are used (set 'video:' in session.yaml to use the video)");
          break;
        }
      }
    }

    if (!video.empty()) {
      if (!options.count_video_frames) {
        ThrowInputError(where, "camera '" + entry.name + "' is recorded as video (" + video.string() +
                                   ") and this index cannot decode video",
                        "Open the session with OpenImageSession (capture/session_io.h)");
      }
      frames.source = FrameSourceKind::kVideo;
      frames.location = video;
      const int count = options.count_video_frames(video);
      for (int k = 0; k < count; ++k) frames.present.push_back(cfg.first_frame + k);
    } else if (has_folder) {
      frames.source = FrameSourceKind::kImages;
      frames.location = image_folder;
      for (const fs::directory_entry& file : fs::directory_iterator(image_folder, ec)) {
        if (!IsRegularOrLink(file)) continue;
        const std::string name = file.path().filename().string();
        const int frame = session.pattern_.Match(name);
        if (frame < 0) {
          if (frames.ignored_files++ == 0 || name < frames.ignored_example) frames.ignored_example = name;
          continue;
        }
        frames.present.push_back(frame);
      }
      if (ec) ThrowInputError(image_folder.string(), "cannot list the folder: " + ec.message());
      std::sort(frames.present.begin(), frames.present.end());
      // Frames below first_frame are outside the session too.
    } else {
      ThrowInputError(where, "camera '" + entry.name + "' has neither an image folder " + image_folder.string() +
                                 " nor a video " + (folder / (entry.name + ".mp4")).string() + " (.avi, .mkv)",
                      "Put its frames there, or name its video with 'video:' in session.yaml");
    }
    session.cameras_.push_back(std::move(frames));
  }

  // 2. The expected frame range.
  SessionSummary& summary = session.summary_;
  summary.first_frame = cfg.first_frame;
  if (cfg.num_frames > 0) {
    summary.last_frame = cfg.first_frame + cfg.num_frames - 1;
  } else {
    summary.last_frame = cfg.first_frame - 1;
    for (const CameraFrames& frames : session.cameras_) {
      if (!frames.present.empty()) summary.last_frame = std::max(summary.last_frame, frames.present.back());
    }
  }

  // 3. Per camera: present / dropped / missing within the range.
  for (size_t c = 0; c < cfg.cameras.size(); ++c) {
    const SessionCamera& entry = cfg.cameras[c];
    CameraFrames& frames = session.cameras_[c];
    std::vector<int> in_range;
    for (int frame : frames.present) {
      if (frame < summary.first_frame || frame > summary.last_frame) {
        frames.outside_range.push_back(frame);
      } else {
        in_range.push_back(frame);
      }
    }
    frames.present = std::move(in_range);
    const std::set<int> declared(entry.dropped_frames.begin(), entry.dropped_frames.end());
    size_t p = 0;
    for (int frame = summary.first_frame; frame <= summary.last_frame; ++frame) {
      const bool present = p < frames.present.size() && frames.present[p] == frame;
      if (present) ++p;
      const bool listed = declared.count(frame) > 0;
      if (present && listed) frames.dropped_but_present.push_back(frame);
      if (!present) (listed ? frames.dropped : frames.missing).push_back(frame);
    }

    const double offset_frames = entry.time_offset * cfg.frame_rate;
    frames.tick_shift = static_cast<int>(std::lround(offset_frames));
    frames.residual_frames = offset_frames - frames.tick_shift;
    frames.synchronised = std::abs(frames.residual_frames) <= options.match_tolerance + 1e-9;

    const std::string location = frames.location.string();
    if (frames.present.empty() && frames.outside_range.empty()) {
      if (frames.ignored_files > 0) {
        warnings.push_back("camera '" + frames.name + "': none of the " + CountOf(frames.ignored_files, "file") +
                           " in " + location + " is named like '" + cfg.frame_pattern + "' (e.g. " +
                           Quote(frames.ignored_example) + "): fix frame_pattern in session.yaml or rename the files");
      } else {
        warnings.push_back("camera '" + frames.name + "' has no frames in " + location +
                           ": it takes part in no tick; add its frames or remove it from session.yaml");
      }
    }
    if (!frames.missing.empty()) {
      warnings.push_back("camera '" + frames.name + "': " + CountOf(frames.missing.size(), "frame") +
                         " missing from " + location + " and not listed in its dropped_frames (" +
                         FormatFrameRanges(frames.missing) + "): restore the files, or list them under "
                         "dropped_frames in session.yaml if the camera did not record them; those ticks are "
                         "tracked without '" + frames.name + "'");
    }
    if (!frames.dropped_but_present.empty()) {
      warnings.push_back("camera '" + frames.name + "': frames " + FormatFrameRanges(frames.dropped_but_present) +
                         " are listed as dropped in session.yaml, yet their files exist in " + location +
                         ": the files are used; remove them from dropped_frames or delete the files");
    }
    if (!frames.outside_range.empty()) {
      const int last_found = frames.outside_range.back();
      std::string hint = cfg.num_frames > 0 && last_found > summary.last_frame
                             ? "raise num_frames to " + std::to_string(last_found - cfg.first_frame + 1) +
                                   " to use them"
                             : "check first_frame and num_frames in session.yaml";
      warnings.push_back("camera '" + frames.name + "': " + CountOf(frames.outside_range.size(), "frame") +
                         " outside the session's range " + std::to_string(summary.first_frame) + "-" +
                         std::to_string(summary.last_frame) + (frames.outside_range.size() == 1 ? " is" : " are") +
                         " not used (" +
                         FormatFrameRanges(frames.outside_range) + "): " + hint);
    }
    if (!frames.synchronised) {
      warnings.push_back("camera '" + frames.name + "': its time_offset " + YamlNumber(entry.time_offset) +
                         " s puts its frames " + FormatFixed(std::abs(frames.residual_frames), 3) +
                         " frame intervals from the session clock, more than match_tolerance " +
                         YamlNumber(options.match_tolerance) +
                         ": it is left out of every tick; check time_offset or raise match_tolerance");
    }
  }

  // 4. Ticks: every tick some synchronised camera has a frame for.
  std::set<int> ticks;
  for (const CameraFrames& frames : session.cameras_) {
    if (!frames.synchronised) continue;
    for (int frame : frames.present) ticks.insert(frame + frames.tick_shift);
  }
  const size_t num_cameras = session.cameras_.size();
  for (int tick : ticks) {
    MatchedFrame match;
    match.tick = tick;
    match.time = cfg.start_time + (tick - cfg.first_frame) / cfg.frame_rate;
    match.frames.assign(num_cameras, -1);
    match.times.assign(num_cameras, std::numeric_limits<double>::quiet_NaN());
    for (size_t c = 0; c < num_cameras; ++c) {
      const CameraFrames& frames = session.cameras_[c];
      const int frame = tick - frames.tick_shift;
      if (!frames.synchronised || !frames.HasFrame(frame)) continue;
      match.frames[c] = frame;
      match.times[c] = cfg.FrameTime(cfg.cameras[c], frame);
    }
    if (match.NumCameras() == static_cast<int>(num_cameras)) ++summary.ticks_all_cameras;
    session.matches_.push_back(std::move(match));
  }
  summary.num_ticks = static_cast<int>(session.matches_.size());

  // 5. Per-camera counts, and whether they differ.
  const int expected = std::max(0, summary.last_frame - summary.first_frame + 1);
  std::set<int> present_counts;
  std::vector<std::string> counts;  // "name present" per camera
  for (size_t c = 0; c < num_cameras; ++c) {
    const CameraFrames& frames = session.cameras_[c];
    SessionCameraSummary camera;
    camera.name = frames.name;
    camera.source = frames.source;
    camera.expected = expected;
    camera.present = static_cast<int>(frames.present.size());
    camera.dropped = static_cast<int>(frames.dropped.size());
    camera.missing = static_cast<int>(frames.missing.size());
    for (const MatchedFrame& match : session.matches_) camera.matched += match.frames[c] >= 0 ? 1 : 0;
    present_counts.insert(camera.present);
    counts.push_back(camera.name + " " + std::to_string(camera.present));
    summary.cameras.push_back(camera);
  }
  summary.frame_counts_differ = present_counts.size() > 1;
  // Warn only where the difference is not fully explained by declared drops.
  std::set<int> accounted_counts;
  for (const SessionCameraSummary& camera : summary.cameras) accounted_counts.insert(camera.present + camera.dropped);
  if (accounted_counts.size() > 1) {
    warnings.push_back("frame counts differ between cameras (" + Join(counts) + " of " + CountOf(expected, "frame") +
                       "): nothing is truncated; each tick uses the cameras that have a frame for it "
                       "(see the dropped and missing frames per camera)");
  }
  return session;
}

}  // namespace legtrack
