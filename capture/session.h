// Image sessions (DESIGN.md "File contracts: Image sessions" and "Time"): session.yaml, the
// frame-name pattern, and an index of the frames each camera has on disk, matched across cameras by
// time. This target (legtrack::session) only lists folders; loading pixels and decoding video is in
// capture/session_io.h (legtrack::capture_io), which links OpenCV's imgcodecs (through
// core/image_file.h) and videoio, so that tests of the index do not load their ~200 shared libraries.
//
// A session folder:
//
//   <session>/session.yaml
//   <session>/<camera_name>/<frame file>     one image per frame, named by `frame_pattern`, or
//   <session>/<camera_name>.mp4 (.avi, .mkv) one video per camera, decoded in order
//
// session.yaml:
//
//   frame_rate: 60                  # Hz, > 0; the same for every camera
//   frame_pattern: "{frame:06d}.png"  # file name of a frame inside <camera_name>/ (FramePattern)
//   start_time: 0                   # seconds: session time of the first frame (optional, default 0)
//   first_frame: 0                  # number of the first frame (optional, default 0)
//   num_frames: 600                 # optional: frames first_frame .. first_frame + num_frames - 1
//                                   #   are expected from every camera; absent: up to the highest
//                                   #   frame number any camera has
//   cameras:                        # every camera of the session, names as in rig.yaml
//     - name: cam1
//       time_offset: 0.0            # seconds (optional, default 0), see "Time" below
//       dropped_frames: [17, 18]    # optional: frame numbers this camera did not record
//       video: cam1.mp4             # optional: the camera's video, relative to the session folder
//
// Time. Frame i (its number in the file name, or first_frame + k for the k-th decoded video frame) of
// camera c was exposed at
//
//   t_c(i) = start_time + (i - first_frame) / frame_rate + time_offset_c        (seconds)
//
// so a camera that started 10 ms late has time_offset +0.01. Frames are matched across cameras by
// this time, never by list position: the session clock ticks at T_k = start_time + (k - first_frame)
// / frame_rate (k integer, "session frame k"), and at tick k each camera contributes its frame
// nearest in time, if that frame is on disk and within `match_tolerance` frame intervals of T_k.
//
// Dropped and missing frames. A frame number in the expected range that a camera has no file for is
// "dropped" when session.yaml lists it under the camera's dropped_frames (the capture knew), and
// "missing" otherwise (a gap nobody explained). Both are reported in the Summary with every frame
// number, and the camera is simply absent from those ticks: nothing is truncated to the shortest
// camera, and frame counts that differ between cameras are reported.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/rig.h"

namespace legtrack {

// The file name of a frame. Syntax: literal text with exactly one placeholder,
//   {frame}        the frame number in decimal, no padding          ("{frame}.png": 7.png, 123.png)
//   {frame:0Nd}    zero-padded to at least N digits, 1 <= N <= 9      ("{frame:06d}.png": 000007.png)
// (Python's str.format / C++20 std::format spelling). The literal text may not contain '{', '}',
// '/' or '\'. Frame numbers are >= 0. A file name matches only in its canonical spelling (the one
// Format writes): with {frame:06d}, "0007.png" and "+00007.png" are not frame 7.
class FramePattern {
 public:
  // InputError (prefixed by `where`, e.g. "session.yaml:3:16 (key 'frame_pattern')") on a pattern
  // without exactly one placeholder, an unknown format spec, or a forbidden character.
  static FramePattern Parse(const std::string& pattern, const std::string& where = "");

  // The file name of frame `frame` (>= 0; aborts on a negative number).
  std::string Format(int frame) const;
  // The frame number `file_name` stands for, or -1 if the pattern does not produce that name.
  int Match(const std::string& file_name) const;

  const std::string& text() const { return text_; }
  int width() const { return width_; }  // minimum number of digits; 0 for {frame}

 private:
  std::string text_;
  std::string prefix_;
  std::string suffix_;
  int width_ = 0;
};

// One camera's entry of session.yaml.
struct SessionCamera {
  std::string name;                 // as in rig.yaml; the image folder is <session>/<name>/
  double time_offset = 0.0;         // seconds, added to every frame time of this camera (see "Time")
  std::vector<int> dropped_frames;  // frame numbers the camera did not record; ascending, unique
  std::string video;                // video file relative to the session folder; empty: images
  std::string where;                // position of the entry in session.yaml, for messages (reader)

  bool operator==(const SessionCamera& other) const {  // ignores `where`
    return name == other.name && time_offset == other.time_offset && dropped_frames == other.dropped_frames &&
           video == other.video;
  }
};

struct SessionConfig {
  double frame_rate = 60.0;                    // Hz, > 0 (the paper's cameras grabbed 60 fps)
  std::string frame_pattern = "{frame:06d}.png";  // FramePattern syntax
  double start_time = 0.0;                     // seconds: time of frame first_frame at offset 0
  int first_frame = 0;                         // number of the first frame, >= 0
  int num_frames = -1;                         // expected frames per camera; -1: not declared
  std::vector<SessionCamera> cameras;          // names unique, at least one

  // Time of frame `frame` of `camera` in seconds (formula in the file comment).
  double FrameTime(const SessionCamera& camera, int frame) const {
    return start_time + (frame - first_frame) / frame_rate + camera.time_offset;
  }
  // The camera called `name`, or nullptr.
  const SessionCamera* Find(const std::string& name) const;
  // Empty when usable, else the first problem: frame_rate not finite and > 0, a bad pattern,
  // non-finite start_time or time offset, first_frame < 0, num_frames < -1 or 0, no cameras, an empty
  // or duplicate camera name or one with '/', dropped frames not ascending and unique or below
  // first_frame.
  std::string Validate() const;

  bool operator==(const SessionConfig&) const = default;
};

// Reads session.yaml. InputError naming file:line:column and the key for every problem Validate
// lists, a missing or mistyped key and an unknown key. Dropped frames are sorted on reading; a frame
// listed twice is an error.
SessionConfig ReadSessionConfig(const std::filesystem::path& path);
SessionConfig ParseSessionConfig(const std::string& text, const std::string& name);
// YAML text in the layout above; optional keys with their default values are still written (except
// num_frames = -1 and an empty video). Aborts on a config that fails Validate().
std::string SessionConfigToYaml(const SessionConfig& config);
void WriteSessionConfig(const std::filesystem::path& path, const SessionConfig& config);  // atomic

// The session's cameras checked against a rig: InputError, naming the camera, its line in
// session.yaml and the rig's cameras, for a session camera that `rig` lacks (its calibration is
// unknown, nothing can be tracked with it). Returns warnings (empty when none): rig cameras that the
// session does not have (legal: a session may use a subset of the rig).
std::vector<std::string> CheckSessionCameras(const SessionConfig& config, const Rig& rig,
                                             const std::string& rig_name = "rig.yaml");

enum class FrameSourceKind {
  kImages,  // "images": one file per frame in <session>/<camera>/
  kVideo,   // "video": one video file, decoded in order
};
const char* FrameSourceKindToString(FrameSourceKind kind);
// InputError naming `where`, listing the valid names, for another name.
FrameSourceKind StringToFrameSourceKind(const std::string& name, const std::string& where = "frame source kind");

// What one camera has on disk, in frame numbers. Every frame number of the expected range is in
// exactly one of `present`, `dropped` or `missing`.
struct CameraFrames {
  std::string name;
  FrameSourceKind source = FrameSourceKind::kImages;
  std::filesystem::path location;   // image folder or video file
  std::vector<int> present;         // frames with a file (or decoded video frame), ascending
  std::vector<int> dropped;         // in range, no file, listed in dropped_frames
  std::vector<int> missing;         // in range, no file, not listed: unexplained gaps
  std::vector<int> dropped_but_present;  // listed as dropped, yet a file exists (the file is used)
  std::vector<int> outside_range;   // files beyond first_frame + num_frames - 1 (not used)
  int ignored_files = 0;            // files in the folder that the pattern does not match
  std::string ignored_example;      // one of them, for the warning
  // Time alignment with the session clock: frame i of this camera is nearest to tick
  // i + tick_shift, off by residual_frames frame intervals (|residual| <= 0.5).
  int tick_shift = 0;
  double residual_frames = 0.0;
  bool synchronised = true;         // |residual_frames| <= match_tolerance

  bool HasFrame(int frame) const;   // binary search in `present`
};

// One tick of the session clock: which frame of each camera belongs to it.
struct MatchedFrame {
  int tick = 0;                  // session frame number k
  double time = 0.0;             // T_k, seconds
  std::vector<int> frames;       // per camera (session.yaml order): frame number, or -1 for none
  std::vector<double> times;     // per camera: t_c(frame) in seconds, NaN where frames is -1

  int NumCameras() const;        // cameras with a frame at this tick
};

struct SessionIndexOptions {
  // Largest time difference, in frame intervals, between a session tick and the frame a camera
  // contributes to it. Range (0, 0.5]. The default 0.5 always takes the nearest frame, so a camera
  // whose offset is not a whole number of frames still contributes (its true frame times are in
  // MatchedFrame::times for a tracker that wants them). Lower it (e.g. 0.1) to leave out cameras
  // whose frames are not near-simultaneous with the session clock; such a camera is then absent from
  // every tick and named in a warning (its offset is constant, so it matches all ticks or none).
  double match_tolerance = 0.5;
  // Counts the frames of a camera's video (exactly, by decoding). Unset: a session with a video
  // camera is an InputError; capture/session_io.h's OpenImageSession sets it.
  std::function<int(const std::filesystem::path&)> count_video_frames;

  // Throws InputError naming the bad field: "SessionIndexOptions.<field> = <value>: <rule>".
  void Validate() const;
};

struct SessionCameraSummary {
  std::string name;
  FrameSourceKind source = FrameSourceKind::kImages;
  int expected = 0;   // frame numbers in the expected range
  int present = 0;
  int dropped = 0;
  int missing = 0;
  int matched = 0;    // ticks this camera contributes to
};

// The outcome of indexing a session (a numerical outcome, not an error: a session with gaps is
// usable). Ceres-style: BriefReport() for a line, FullReport() for every frame number.
struct SessionSummary {
  int first_frame = 0;        // expected frame range, inclusive; last < first when no frame exists
  int last_frame = -1;
  int num_ticks = 0;          // ticks with at least one camera
  int ticks_all_cameras = 0;  // ticks at which every camera has a frame
  // Cameras have different numbers of present frames. A warning says so unless the differences are
  // all declared drops.
  bool frame_counts_differ = false;
  std::vector<SessionCameraSummary> cameras;
  // Problems a user can act on, one sentence each, naming the camera, the frames (as ranges) and
  // what to do. Empty when every camera has every expected frame and is synchronised.
  std::vector<std::string> warnings;

  bool IsComplete() const { return warnings.empty(); }
  // Usable: at least one tick has a frame of every camera.
  bool IsUsable() const { return ticks_all_cameras > 0; }
  std::string BriefReport() const;
  std::string FullReport() const;
};

// The index of a session's frames.
class ImageSession {
 public:
  // Reads <folder>/session.yaml and indexes the frames on disk.
  static ImageSession Open(const std::filesystem::path& folder, const SessionIndexOptions& options = {});
  // Indexes `config` against the files in `folder` (session.yaml is not read). InputError on a
  // config that fails Validate(), options that fail Validate(), a camera with neither an image folder
  // nor a video (naming both places looked at), a video camera without options.count_video_frames.
  static ImageSession Index(const std::filesystem::path& folder, SessionConfig config,
                            const SessionIndexOptions& options = {});

  const std::filesystem::path& folder() const { return folder_; }
  const SessionConfig& config() const { return config_; }
  const std::vector<CameraFrames>& cameras() const { return cameras_; }
  // The camera called `name`; InputError listing the session's cameras if there is none.
  const CameraFrames& camera(const std::string& name) const;
  int CameraIndex(const std::string& name) const;  // -1 if unknown
  // Ticks with at least one camera, ascending.
  const std::vector<MatchedFrame>& matches() const { return matches_; }
  const SessionSummary& summary() const { return summary_; }
  // Path of frame `frame` of an image camera (whether or not the file exists).
  std::filesystem::path FramePath(const std::string& camera, int frame) const;
  // CheckSessionCameras for this session's config.
  std::vector<std::string> CheckAgainstRig(const Rig& rig, const std::string& rig_name = "rig.yaml") const;

 private:
  std::filesystem::path folder_;
  SessionConfig config_;
  FramePattern pattern_;
  std::vector<CameraFrames> cameras_;
  std::vector<MatchedFrame> matches_;
  SessionSummary summary_;
};

// "3-5, 9, 12-13" for ascending frame numbers; at most `max_items` ranges, then "... (N more)".
std::string FormatFrameRanges(const std::vector<int>& frames, int max_items = 12);

}  // namespace legtrack
