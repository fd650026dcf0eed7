#include "track/overlay.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>

#include "core/cv_view.h"
#include "core/error.h"

namespace legtrack {

void DrawOverlay(const ImageU8& image, const ModelView& view, const ImageF& phi,
                 const std::vector<Eigen::Vector2d>& matched_pixels, const std::string& caption, double confidence,
                 ImageU8* out) {
  out->Reshape(image.width, image.height + kOverlayStripHeight, 3);
  cv::Mat canvas = CvView(*out);
  cv::Mat top = canvas.rowRange(0, image.height);
  if (image.channels == 1) {
    cv::cvtColor(CvView(image), top, cv::COLOR_GRAY2BGR);
  } else {
    CvView(image).copyTo(top);
  }
  // Extracted contour: pixels of the ROI where phi changes sign to the right or below.
  const PixelRect& roi = view.roi();
  if (phi.IsValid() && phi.width == image.width && phi.height == image.height) {
    for (int y = roi.y0; y + 1 < roi.y1; ++y) {
      const float* row = phi.Pixel(0, y);
      const float* next = phi.Pixel(0, y + 1);
      for (int x = roi.x0; x + 1 < roi.x1; ++x) {
        if ((row[x] > 0) != (row[x + 1] > 0) || (row[x] > 0) != (next[x] > 0)) {
          top.at<cv::Vec3b>(y, x) = cv::Vec3b(255, 0, 255);
        }
      }
    }
  }
  for (const ModelContourPoint& p : view.contour()) {
    cv::circle(top, cv::Point2d(p.pixel.x(), p.pixel.y()), 1, cv::Scalar(0, 255, 0), cv::FILLED, cv::LINE_AA);
  }
  for (const Eigen::Vector2d& q : matched_pixels) {
    const cv::Point2d c(q.x(), q.y());
    top.at<cv::Vec3b>(std::clamp(static_cast<int>(c.y + 0.5), 0, image.height - 1),
                      std::clamp(static_cast<int>(c.x + 0.5), 0, image.width - 1)) = cv::Vec3b(0, 255, 255);
  }
  cv::Mat strip = canvas.rowRange(image.height, image.height + kOverlayStripHeight);
  strip.setTo(cv::Scalar(24, 24, 24));
  int text_x = 6;
  if (confidence >= 0.0) {
    const int bar = 80;
    const double c = std::clamp(confidence, 0.0, 1.0);
    const cv::Scalar colour = c >= 0.6 ? cv::Scalar(80, 200, 80) : c >= 0.3 ? cv::Scalar(60, 190, 230)
                                                                          : cv::Scalar(60, 60, 230);
    cv::rectangle(strip, cv::Rect(6, 8, bar, 12), cv::Scalar(70, 70, 70), cv::FILLED);
    cv::rectangle(strip, cv::Rect(6, 8, static_cast<int>(bar * c + 0.5), 12), colour, cv::FILLED);
    text_x = 6 + bar + 8;
  }
  cv::putText(strip, caption, cv::Point(text_x, 19), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(230, 230, 230), 1,
              cv::LINE_AA);
}

struct OverlayVideo::Impl {
  cv::VideoWriter writer;
  std::filesystem::path path;
  int width = 0, height = 0;
};

OverlayVideo::OverlayVideo() : impl_(std::make_unique<Impl>()) {}
OverlayVideo::~OverlayVideo() = default;
OverlayVideo::OverlayVideo(OverlayVideo&&) noexcept = default;
OverlayVideo& OverlayVideo::operator=(OverlayVideo&&) noexcept = default;

void OverlayVideo::Open(const std::filesystem::path& path, int width, int height, double fps) {
  impl_->path = path;
  impl_->width = width;
  impl_->height = height;
  impl_->writer.open(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps,
                     cv::Size(width, height), true);
  if (!impl_->writer.isOpened()) {
    ThrowInputError(path.string(), "OpenCV cannot open a video writer (mp4v) here",
                    "Turn the overlay video off, or install an OpenCV with the ffmpeg backend");
  }
}

bool OverlayVideo::is_open() const { return impl_->writer.isOpened(); }

void OverlayVideo::Write(const ImageU8& frame) {
  LEGTRACK_CHECK(frame.width == impl_->width && frame.height == impl_->height && frame.channels == 3)
      << "overlay frame " << frame.width << "x" << frame.height << " for a video of " << impl_->width << "x"
      << impl_->height;
  impl_->writer.write(CvView(frame));
}

void OverlayVideo::Close() { impl_->writer.release(); }

}  // namespace legtrack
