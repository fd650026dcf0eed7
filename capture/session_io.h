// Pixels of image sessions: loading and saving frame images, decoding videos, and a loader that
// serves any (camera, frame) of an ImageSession. Target legtrack::session_io, which links OpenCV's
// imgcodecs and videoio (about 200 shared libraries at process start): link it only where pixels are
// needed, the index in capture/session.h does not need it.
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

namespace legtrack {

enum class ColorMode {
  kAsStored,  // "as_stored": gray files give 1 channel, colour files 3 (BGR); alpha is dropped
  kGray,      // "gray": always 1 channel (OpenCV's BGR -> gray weights)
  kBgr,       // "bgr": always 3 channels
};
const char* ColorModeToString(ColorMode mode);
ColorMode StringToColorMode(const std::string& name, const std::string& where = "");

// Reads an 8-bit image file (PNG, JPEG, PGM/PPM, BMP, TIFF: whatever imgcodecs reads). InputError
// naming the path when the file is missing or cannot be decoded; 16-bit files are scaled to 8 bits
// (value / 257), so a 16-bit image is an error only if it is unreadable.
ImageU8 LoadImage(const std::filesystem::path& path, ColorMode mode = ColorMode::kAsStored);
// Writes an image atomically; the format follows the extension (.png lossless, .jpg quality 95).
// InputError naming the path on an extension OpenCV cannot encode or an unwritable folder.
void SaveImage(const std::filesystem::path& path, const ImageU8& image);

// Sequential decoding of one video file (ffmpeg backend).
class VideoReader {
 public:
  // InputError naming the path when the file does not exist or ffmpeg cannot open it.
  explicit VideoReader(const std::filesystem::path& path, ColorMode mode = ColorMode::kAsStored);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  // Decodes the next frame into *image; false at the end of the video.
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

  // Frame `frame` (a frame number, as in CameraFrames::present) of camera `camera`. InputError when
  // the camera has no such frame (naming the camera, the frame and why: dropped, missing, outside the
  // range) or the file cannot be read.
  ImageU8 Load(const std::string& camera, int frame);

 private:
  const ImageSession& session_;
  ColorMode mode_;
  const Rig* rig_;
  std::map<std::string, std::unique_ptr<VideoReader>> videos_;
};

}  // namespace legtrack
