// WriteTargetAndImages (separate from target_generator.cc: it needs imgcodecs through WritePng).
#include "calib/target_generator.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/csv.h"
#include "core/error.h"
#include "core/image_file.h"
#include "core/output_transaction.h"
#include "core/text.h"

namespace legtrack {

void CheckPrintCost(const Target& target) {
  double pixels = 0;
  double largest_dpi = 0;
  for (const PrintedFace& face : target.faces) {
    pixels += static_cast<double>(face.size_px.x()) * face.size_px.y();
    largest_dpi = std::max(largest_dpi, face.dpi);
  }
  if (pixels <= kMaxPrintPixels) return;
  const PrintedFace& first = target.faces.front();
  std::ostringstream problem, hint;
  problem << "printing at " << FormatDouble(largest_dpi) << " dpi would draw " << CountOf(target.faces.size(), "face image")
          << " of " << first.size_px.x() << " x " << first.size_px.y() << " pixels"
          << (target.faces.size() > 1 ? " (the first)" : "") << ", " << FormatDouble(std::round(pixels / 1e7) / 100)
          << " gigapixels in all (as many GB of memory, and minutes of drawing), above the limit of "
          << FormatDouble(kMaxPrintPixels / 1e6) << " megapixels";
  hint << "Is --dpi a slip (3000 for 300)? Office printers print 300-1200 dpi, and a tag needs only a few dots "
       << "per code cell";
  ThrowInputError("dpi", problem.str(), hint.str());
}

Target WriteTargetAndImages(const std::filesystem::path& yaml_path, const Target& target) {
  CheckOutputFile(yaml_path, "--out");
  CheckPrintCost(target);
  // The YAML and its face images together or not at all (core/output_transaction.h).
  OutputTransaction transaction;
  Target written = target;
  const std::string stem = yaml_path.stem().string();
  const std::filesystem::path folder = yaml_path.parent_path();
  for (PrintedFace& face : written.faces) {
    face.image = stem + "_" + target.faces[&face - written.faces.data()].image;
    WritePng(folder / face.image, RenderFaceImage(written, face), {.compression = kPngOpenCvDefault, .dpi = face.dpi});
  }
  WriteTarget(yaml_path, written);
  transaction.Commit();
  return written;
}

}  // namespace legtrack
