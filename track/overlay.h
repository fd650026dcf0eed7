// Pictures of the tracker at work, for people: one camera's image with the projected model's
// occluding contour (green), the extracted contour, Phi's zero level (magenta), the matched image
// points (yellow), and a strip under the image with the frame, the view's confidence and counts.
// Plus the overlay video of a camera (OpenCV VideoWriter, mp4v in .mp4).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/image.h"
#include "track/model_view.h"

namespace legtrack {

// The height of the caption strip under the image, px.
inline constexpr int kOverlayStripHeight = 28;

// Draws the overlay into *out (image width x (height + kOverlayStripHeight), 3 channels BGR; its
// buffer reused). `image`: 1 or 3 channels. `phi`: the camera's level set (may be empty: no extracted
// contour drawn), searched inside view.roi() only. `caption`: the strip's text; `confidence` in [0, 1]
// draws the strip's bar (negative: none).
void DrawOverlay(const ImageU8& image, const ModelView& view, const ImageF& phi,
                 const std::vector<Eigen::Vector2d>& matched_pixels, const std::string& caption, double confidence,
                 ImageU8* out);

// One camera's overlay video. Frames must all have the size of the first.
class OverlayVideo {
 public:
  OverlayVideo();
  ~OverlayVideo();
  OverlayVideo(OverlayVideo&&) noexcept;
  OverlayVideo& operator=(OverlayVideo&&) noexcept;
  // Opens `path` for frames of width x height at `fps`. InputError naming the path when OpenCV's
  // writer cannot open it (no codec).
  void Open(const std::filesystem::path& path, int width, int height, double fps);
  bool is_open() const;
  void Write(const ImageU8& frame);
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace legtrack
