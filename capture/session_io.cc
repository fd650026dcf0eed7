#include "capture/session_io.h"

#include <algorithm>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <system_error>

#include "core/atomic_file.h"
#include "core/enum_names.h"

namespace legtrack {
namespace {

constexpr EnumName<ColorMode> kColorModeNames[] = {
    {ColorMode::kAsStored, "as_stored"},
    {ColorMode::kGray, "gray"},
    {ColorMode::kBgr, "bgr"},
};

namespace fs = std::filesystem;

// Converts an 8-bit (or 16-bit) OpenCV image of 1, 3 or 4 channels to ImageU8 in `mode`.
ImageU8 FromMat(const cv::Mat& input, ColorMode mode, const std::string& what) {
  cv::Mat mat = input;
  if (mat.depth() == CV_16U) {
    mat.convertTo(mat, CV_8U, 1.0 / 257.0);
  } else if (mat.depth() != CV_8U) {
    ThrowInputError(what, "unsupported pixel depth (OpenCV depth " + std::to_string(mat.depth()) + ")",
                    "Store frames as 8-bit (or 16-bit) gray or colour images");
  }
  const int channels = mat.channels();
  cv::Mat converted;
  const bool want_gray = mode == ColorMode::kGray || (mode == ColorMode::kAsStored && channels == 1);
  if (want_gray) {
    if (channels == 1) {
      converted = mat;
    } else {
      cv::cvtColor(mat, converted, channels == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
    }
  } else {
    if (channels == 3) {
      converted = mat;
    } else {
      cv::cvtColor(mat, converted, channels == 4 ? cv::COLOR_BGRA2BGR : cv::COLOR_GRAY2BGR);
    }
  }
  ImageU8 image(converted.cols, converted.rows, converted.channels());
  for (int y = 0; y < converted.rows; ++y) {
    std::memcpy(image.Row(y), converted.ptr<std::uint8_t>(y), image.Stride());
  }
  return image;
}

}  // namespace

const char* ColorModeToString(ColorMode mode) { return EnumToName(kColorModeNames, mode); }

ColorMode StringToColorMode(const std::string& name, const std::string& where) {
  return EnumFromName(kColorModeNames, name, where, "colour mode");
}

ImageU8 LoadImage(const std::filesystem::path& path, ColorMode mode) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) ThrowInputError(path.string(), "no such image file");
  const cv::Mat mat = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (mat.empty()) {
    ThrowInputError(path.string(), "cannot decode the image", "Is it a PNG, JPEG, PGM/PPM, BMP or TIFF file?");
  }
  return FromMat(mat, mode, path.string());
}

void SaveImage(const std::filesystem::path& path, const ImageU8& image) {
  LEGTRACK_CHECK(image.IsValid()) << "saving an invalid image to " << path;
  const cv::Mat mat(image.height, image.width, CV_8UC(image.channels), const_cast<std::uint8_t*>(image.data.data()));
  std::vector<int> params;
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return std::tolower(c); });
  if (extension == ".jpg" || extension == ".jpeg") params = {cv::IMWRITE_JPEG_QUALITY, 95};
  std::vector<std::uint8_t> bytes;
  bool ok = false;
  try {
    ok = !extension.empty() && cv::imencode(extension, mat, bytes, params);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) {
    ThrowInputError(path.string(), "cannot encode an image as '" + extension + "'", "Use .png (lossless) or .jpg");
  }
  WriteFileAtomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

// ---------------------------------------------------------------------------------------------------
// VideoReader

struct VideoReader::Impl {
  cv::VideoCapture capture;
  cv::Mat frame;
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
  *image = FromMat(impl_->frame, mode_, path_.string() + " frame " + std::to_string(position_));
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
  ImageU8 image;
  std::string source;
  if (frames.source == FrameSourceKind::kImages) {
    const fs::path path = session_.FramePath(camera_name, frame);
    source = path.string();
    image = LoadImage(path, mode_);
  } else {
    std::unique_ptr<VideoReader>& reader = videos_[camera_name];
    if (!reader) reader = std::make_unique<VideoReader>(frames.location, mode_);
    const int index = frame - session_.config().first_frame;
    source = frames.location.string() + " (decoded frame " + std::to_string(index) + ")";
    if (!reader->SeekTo(index) || !reader->Read(&image)) {
      ThrowInputError(source, what + ": the video ended early", "Was the file changed after the session was indexed?");
    }
  }
  if (rig_ != nullptr) {
    const Camera* camera = rig_->Find(camera_name);
    if (camera == nullptr) {
      ThrowInputError(source, "camera '" + camera_name + "' is not in the rig");
    }
    if (camera->width != image.width || camera->height != image.height) {
      ThrowInputError(source,
                      "image is " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                          " but the rig's camera '" + camera_name + "' has image_size [" +
                          std::to_string(camera->width) + ", " + std::to_string(camera->height) + "]",
                      "Use the rig calibrated for these images");
    }
  }
  return image;
}

}  // namespace legtrack
