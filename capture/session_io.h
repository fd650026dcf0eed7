// Pixels of image sessions: decoding videos, and a loader that serves any (camera, frame) of an
// ImageSession (frame image files through core/image_file.h). Target legtrack::capture_io, which links
// OpenCV's imgcodecs and videoio (about 200 shared libraries at process start): link it only where
// pixels are needed, the index in capture/session.h does not need it.
//
// Video is decoded by cv::VideoCapture with the ffmpeg backend (cv::CAP_FFMPEG), strictly in order:
// the k-th decoded frame is frame first_frame + k of the session. The ffmpeg backend reads MJPG
// .avi, mp4v/H.264 .mp4 and FFV1 .mkv; FFV1 is lossless, so a simulator that writes FFV1 gets its
// frames back byte for byte.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "capture/session.h"
#include "core/image.h"
#include "core/image_file.h"

namespace legtrack {

// Sequential decoding of one video file (ffmpeg backend), in a core/image_file.h ColorMode (gray from
// the decoded BGR frame by core/image_file.h ConvertColor).
class VideoReader {
 public:
  // InputError naming the path when the file does not exist or ffmpeg cannot open it.
  explicit VideoReader(const std::filesystem::path& path, ColorMode mode = ColorMode::kAsStored);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  // Decodes the next frame into *image (its buffer reused when the frame has its shape); false at the
  // end of the video.
  bool Read(ImageU8* image);
  // Decodes and drops frames until the next Read returns frame `index` (0-based decode order);
  // reopens the file when `index` is behind the current position. False if the video is shorter.
  bool SeekTo(int index);
  // Index the next Read returns.
  int position() const { return position_; }
  // The container's frame-rate field (Hz; 0 when the container does not say).
  double FrameRate() const;
  const std::filesystem::path& path() const { return path_; }

  // The exact number of frames, by decoding the whole file (cost: one decode of the video;
  // containers' frame-count fields are estimates, and wrong for some FFV1 .mkv files).
  static int CountFrames(const std::filesystem::path& path);

 private:
  struct Impl;
  void Open();
  std::filesystem::path path_;
  ColorMode mode_;
  std::unique_ptr<Impl> impl_;
  int position_ = 0;
};

// ImageSession::Open with video frame counting (VideoReader::CountFrames) switched on.
ImageSession OpenImageSession(const std::filesystem::path& folder, SessionIndexOptions options = {});

// Serves the pixels of any frame of a session. Video cameras keep one decoder each and decode
// forward; asking for an earlier frame reopens the video (reading ticks in order is cheap, random
// access is not). Not thread-safe: use one loader per thread.
class SessionFrameLoader {
 public:
  // `session` must outlive the loader. With `rig`, every loaded frame's size is checked against the
  // camera's image_size there (InputError naming the file and both sizes).
  SessionFrameLoader(const ImageSession& session, ColorMode mode = ColorMode::kAsStored,
                     const Rig* rig = nullptr);
  ~SessionFrameLoader();

  // Frame `frame` (a frame number, as in CameraFrames::present) of camera `camera`: image files by
  // core/image_file.h ReadImageU8. InputError when the camera has no such frame (naming the camera,
  // the frame and why: dropped, missing, outside the range) or the file cannot be read.
  ImageU8 Load(const std::string& camera, int frame);
  // The same pixels into *image, its buffer reused when the frame has its size and channels (no
  // allocation per frame: keep one image per camera). On an InputError the contents are unspecified.
  void LoadInto(const std::string& camera, int frame, ImageU8* image);

 private:
  const ImageSession& session_;
  ColorMode mode_;
  const Rig* rig_;
  std::map<std::string, std::unique_ptr<VideoReader>> videos_;
};

}  // namespace legtrack
