// WriteTargetAndImages (separate from target_generator.cc: it needs imgcodecs through WritePng).
#include "calib/target_generator.h"

#include "core/image_file.h"

namespace legtrack::calib {

Target WriteTargetAndImages(const std::filesystem::path& yaml_path, const Target& target) {
  Target written = target;
  const std::string stem = yaml_path.stem().string();
  const std::filesystem::path folder = yaml_path.parent_path();
  for (TargetFace& face : written.faces) {
    face.image = stem + "_" + target.faces[&face - written.faces.data()].image;
    WritePng(folder / face.image, RenderFaceImage(written, face), {.compression = kPngOpenCvDefault, .dpi = face.dpi});
  }
  WriteTarget(yaml_path, written);
  return written;
}

}  // namespace legtrack::calib
