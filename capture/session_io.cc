#include "capture/session_io.h"

#include <algorithm>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <system_error>
#include <utility>

#include "core/error.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;

// A decoded video frame (8 bits, 1 or 3 channels: the ffmpeg backend gives BGR) into *image in `mode`
// (its buffer reused when the shape matches; a conversion goes through *scratch).
// An error names the video and the frame's decode index.
void FrameInto(const cv::Mat& frame, ColorMode mode, const fs::path& video, int index, ImageU8* scratch,
               ImageU8* image) {
  if (frame.type() != CV_8UC3 && frame.type() != CV_8UC1) {
    ThrowInputError(video.string() + " frame " + std::to_string(index),
                    "unsupported decoded frame (OpenCV type " + std::to_string(frame.type()) + ")",
                    "Store frames as 8-bit gray or colour video, or as image files");
  }
  const bool convert = (mode == ColorMode::kGray && frame.channels() != 1) ||
                       (mode == ColorMode::kBgr && frame.channels() != 3);
  ImageU8* const pixels = convert ? scratch : image;
  pixels->Reshape(frame.cols, frame.rows, frame.channels());
  for (int y = 0; y < frame.rows; ++y) std::memcpy(pixels->Row(y), frame.ptr<std::uint8_t>(y), pixels->Stride());
  if (convert) ConvertColorInto(*scratch, mode, image);
}

}  // namespace

// ---------------------------------------------------------------------------------------------------
// VideoReader

struct VideoReader::Impl {
  cv::VideoCapture capture;
  cv::Mat frame;
  ImageU8 scratch;  // the frame before a colour conversion
};

VideoReader::VideoReader(const std::filesystem::path& path, ColorMode mode) : path_(path), mode_(mode) { Open(); }

VideoReader::~VideoReader() = default;

void VideoReader::Open() {
  std::error_code ec;
  if (!fs::is_regular_file(path_, ec)) ThrowInputError(path_.string(), "no such video file");
  impl_ = std::make_unique<Impl>();
  impl_->capture.open(path_.string(), cv::CAP_FFMPEG);
  if (!impl_->capture.isOpened()) {
    ThrowInputError(path_.string(), "ffmpeg cannot open the video",
                    "Supported: MJPG .avi, mp4v/H.264 .mp4, FFV1 .mkv; or store the frames as images");
  }
  position_ = 0;
}

bool VideoReader::Read(ImageU8* image) {
  if (!impl_->capture.read(impl_->frame) || impl_->frame.empty()) return false;
  FrameInto(impl_->frame, mode_, path_, position_, &impl_->scratch, image);
  ++position_;
  return true;
}

bool VideoReader::SeekTo(int index) {
  LEGTRACK_CHECK(index >= 0) << "negative video frame index " << index;
  if (index < position_) Open();
  while (position_ < index) {
    if (!impl_->capture.grab()) return false;
    ++position_;
  }
  return true;
}

double VideoReader::FrameRate() const { return impl_->capture.get(cv::CAP_PROP_FPS); }

int VideoReader::CountFrames(const std::filesystem::path& path) {
  VideoReader reader(path);
  int count = 0;
  while (reader.impl_->capture.grab()) ++count;
  return count;
}

ImageSession OpenImageSession(const std::filesystem::path& folder, SessionIndexOptions options) {
  options.count_video_frames = [](const fs::path& path) { return VideoReader::CountFrames(path); };
  return ImageSession::Open(folder, options);
}

// ---------------------------------------------------------------------------------------------------
// SessionFrameLoader

SessionFrameLoader::SessionFrameLoader(const ImageSession& session, ColorMode mode, const Rig* rig)
    : session_(session), mode_(mode), rig_(rig) {}

SessionFrameLoader::~SessionFrameLoader() = default;

ImageU8 SessionFrameLoader::Load(const std::string& camera_name, int frame) {
  ImageU8 image;
  LoadInto(camera_name, frame, &image);
  return image;
}

void SessionFrameLoader::LoadInto(const std::string& camera_name, int frame, ImageU8* image) {
  LEGTRACK_CHECK(image != nullptr);
  const CameraFrames& frames = session_.camera(camera_name);
  const std::string what = "camera '" + camera_name + "' frame " + std::to_string(frame);
  if (!frames.HasFrame(frame)) {
    std::string why = "it is outside the session's frames";
    if (std::binary_search(frames.dropped.begin(), frames.dropped.end(), frame)) {
      why = "it is listed as dropped in session.yaml";
    } else if (std::binary_search(frames.missing.begin(), frames.missing.end(), frame)) {
      why = "its file is missing";
    }
    ThrowInputError(frames.location.string(), what + " does not exist: " + why,
                    "Load only frames listed in the session index (ImageSession::matches)");
  }
  std::string source;
  if (frames.source == FrameSourceKind::kImages) {
    const fs::path path = session_.FramePath(camera_name, frame);
    source = path.string();
    ReadImageU8Into(path, mode_, image);
  } else {
    std::unique_ptr<VideoReader>& reader = videos_[camera_name];
    if (!reader) reader = std::make_unique<VideoReader>(frames.location, mode_);
    const int index = frame - session_.config().first_frame;
    source = frames.location.string() + " (decoded frame " + std::to_string(index) + ")";
    if (!reader->SeekTo(index) || !reader->Read(image)) {
      ThrowInputError(source, what + ": the video ended early", "Was the file changed after the session was indexed?");
    }
  }
  if (rig_ != nullptr) {
    const Camera* camera = rig_->Find(camera_name);
    if (camera == nullptr) {
      ThrowInputError(source, "camera '" + camera_name + "' is not in the rig");
    }
    if (camera->width != image->width || camera->height != image->height) {
      ThrowInputError(source,
                      "image is " + std::to_string(image->width) + "x" + std::to_string(image->height) +
                          " but the rig's camera '" + camera_name + "' has image_size [" +
                          std::to_string(camera->width) + ", " + std::to_string(camera->height) + "]",
                      "Use the rig calibrated for these images");
    }
  }
}

}  // namespace legtrack
