#include "calib/detections.h"

#include <cmath>
#include <sstream>

#include "calib/point_target.h"
#include "core/atomic_file.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/yaml_io.h"
#include "core/yaml_kind.h"

namespace legtrack {
namespace {

constexpr char kFormat[] = "legtrack-detections-1";
constexpr char kCacheFormat[] = "legtrack-detection-cache-1";

void EmitTags(YAML::Emitter& out, const std::vector<TagDetection>& tags) {
  out << YAML::BeginSeq;
  for (const TagDetection& t : tags) {
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "id" << YAML::Value << t.id;
    out << YAML::Key << "hamming" << YAML::Value << t.hamming;
    out << YAML::Key << "decision_margin" << YAML::Value << YamlNumber(t.decision_margin);
    out << YAML::Key << "corners" << YAML::Value << YAML::BeginSeq;
    for (const auto& c : t.corners) EmitNumberList(out, {c.x(), c.y()});
    out << YAML::EndSeq << YAML::EndMap;
  }
  out << YAML::EndSeq;
}

std::vector<TagDetection> ParseTags(const YamlMap& parent) {
  std::vector<TagDetection> tags;
  for (const YamlMap& m : parent.MapList("tags")) {
    TagDetection t;
    t.id = m.Get<int>("id");
    t.hamming = m.GetOr<int>("hamming", 0);
    t.decision_margin = m.GetOr<double>("decision_margin", 0.0);
    m.Has("corners");
    const YAML::Node corners = m.node()["corners"];
    if (!corners || !corners.IsSequence() || corners.size() != 4) {
      m.Fail("corners", "expected 4 corners [[x, y] x 4]");
    }
    for (size_t k = 0; k < 4; ++k) {
      const YAML::Node c = corners[k];
      bool ok = c.IsSequence() && c.size() == 2;
      for (size_t j = 0; ok && j < 2; ++j) ok = c[j].IsScalar() && ParseDouble(c[j].Scalar(), &t.corners[k][j]);
      if (!ok) m.Fail("corners", "corner " + std::to_string(k) + " is not two numbers [x, y]");
    }
    m.Finish();
    tags.push_back(t);
  }
  return tags;
}

void EmitPointDetections(YAML::Emitter& out, const std::vector<PointDetection>& points) {
  out << YAML::Key << "points" << YAML::Value << YAML::BeginSeq;
  for (const PointDetection& p : points) {
    out << YAML::Flow << YAML::BeginSeq << p.id << YamlNumber(p.pixel.x()) << YamlNumber(p.pixel.y()) << YAML::EndSeq;
  }
  out << YAML::EndSeq;
}

std::vector<PointDetection> ParsePointDetections(const YamlMap& parent) {
  std::vector<PointDetection> points;
  if (!parent.Has("points")) return points;
  const YAML::Node list = parent.node()["points"];
  if (!list.IsSequence()) parent.Fail("points", "expected a list of [id, x, y]");
  for (size_t i = 0; i < list.size(); ++i) {
    const YAML::Node e = list[i];
    PointDetection p;
    double id = 0;
    bool ok = e.IsSequence() && e.size() == 3 && e[0].IsScalar() && ParseDouble(e[0].Scalar(), &id) &&
              id == std::floor(id) && e[1].IsScalar() && ParseDouble(e[1].Scalar(), &p.pixel.x()) &&
              e[2].IsScalar() && ParseDouble(e[2].Scalar(), &p.pixel.y());
    if (!ok) parent.Fail("points", "entry " + std::to_string(i) + " is not [id, x, y]");
    p.id = static_cast<int>(id);
    points.push_back(p);
  }
  return points;
}

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) quoted += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

}  // namespace

int Detections::NumPoints() const {
  int n = 0;
  for (const auto& camera : cameras)
    for (const auto& frame : camera.frames) n += static_cast<int>(frame.points.size());
  return n;
}

int Detections::NumTags() const {
  int n = 0;
  for (const auto& camera : cameras)
    for (const auto& frame : camera.frames) n += static_cast<int>(frame.tags.size());
  return n;
}

void WriteDetections(const std::filesystem::path& folder, const Detections& detections) {
  YAML::Emitter out;
  out << YAML::Comment("legtrack tag detections. Pixels: OpenCV convention (pixel centres at integer "
                       "coordinates). Corner order: bottom-left, bottom-right, top-right, top-left of the "
                       "upright tag (AprilTag det->p[0..3]).");
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << kFormat;
  const bool points = !detections.point_target.empty();
  if (points) {
    out << YAML::Key << "target" << YAML::Value << detections.point_target;
  } else {
    out << YAML::Key << "family" << YAML::Value << TagFamilyToString(detections.family);
  }
  out << YAML::Key << "detector" << YAML::Value << YAML::DoubleQuoted << detections.detector_key;
  out << YAML::Key << "pixel_convention" << YAML::Value << "opencv";
  out << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  std::ostringstream csv;
  csv << (points ? "camera,frame,point_id,x,y\n" : "camera,frame,tag_id,hamming,decision_margin,x0,y0,x1,y1,x2,y2,x3,y3\n");
  for (const CameraDetections& camera : detections.cameras) {
    out << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << camera.name;
    out << YAML::Key << "image_size" << YAML::Value << YAML::Flow << YAML::BeginSeq << camera.image_width
        << camera.image_height << YAML::EndSeq;
    out << YAML::Key << "frames" << YAML::Value << YAML::BeginSeq;
    for (const FrameDetections& frame : camera.frames) {
      out << YAML::BeginMap;
      out << YAML::Key << "frame" << YAML::Value << YAML::DoubleQuoted << frame.frame;
      out << YAML::Key << "image" << YAML::Value << frame.image;
      out << YAML::Key << "tags" << YAML::Value;
      EmitTags(out, frame.tags);
      if (points) EmitPointDetections(out, frame.points);
      out << YAML::EndMap;
      for (const PointDetection& p : frame.points) {
        csv << CsvField(camera.name) << ',' << CsvField(frame.frame) << ',' << p.id << ',' << FormatDouble(p.pixel.x())
            << ',' << FormatDouble(p.pixel.y()) << '\n';
      }
      for (const TagDetection& t : frame.tags) {
        csv << CsvField(camera.name) << ',' << CsvField(frame.frame) << ',' << t.id << ',' << t.hamming << ','
            << FormatDouble(t.decision_margin);
        for (const auto& c : t.corners) csv << ',' << FormatDouble(c.x()) << ',' << FormatDouble(c.y());
        csv << '\n';
      }
    }
    out << YAML::EndSeq << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  WriteFileAtomically(folder / "detections.csv", csv.str());
  WriteYamlAtomically(folder / "detections.yaml", out);
}

Detections ReadDetections(const std::filesystem::path& folder_or_file) {
  std::error_code ec;
  const std::filesystem::path path = std::filesystem::is_directory(folder_or_file, ec)
                                         ? folder_or_file / "detections.yaml"
                                         : folder_or_file;
  const YamlFile file = YamlFile::Load(path);
  RejectOtherLegtrackKind(file, "a detections file",
                          "Give the detections folder (or its detections.yaml) that legtrack-calibrate detect wrote");
  const YamlMap root = file.RootMap();
  const std::string format = root.Get<std::string>("format");
  if (format != kFormat) root.Fail("format", "unknown format '" + format + "'", std::string("Expected ") + kFormat);
  Detections detections;
  detections.point_target = root.GetOr<std::string>("target", "");
  if (!detections.point_target.empty()) {
    StringToPointBoardKind(detections.point_target, root.Where("target"));  // validates the name
  } else {
    const std::string family = root.Get<std::string>("family");
    detections.family = StringToTagFamily(family, root.Where("family"));
  }
  detections.detector_key = root.GetOr<std::string>("detector", "");
  if (root.GetOr<std::string>("pixel_convention", "opencv") != "opencv") {
    root.Fail("pixel_convention", "only 'opencv' (pixel centres at integer coordinates) is supported");
  }
  for (const YamlMap& cm : root.MapList("cameras")) {
    CameraDetections camera;
    camera.name = cm.Get<std::string>("name");
    const auto size = cm.Get<std::vector<int>>("image_size");
    if (size.size() != 2 || size[0] <= 0 || size[1] <= 0) cm.Fail("image_size", "expected [width, height] > 0");
    camera.image_width = size[0];
    camera.image_height = size[1];
    for (const YamlMap& fm : cm.MapList("frames")) {
      FrameDetections frame;
      frame.frame = fm.Get<std::string>("frame");
      frame.image = fm.GetOr<std::string>("image", "");
      frame.tags = ParseTags(fm);
      frame.points = ParsePointDetections(fm);
      fm.Finish();
      camera.frames.push_back(std::move(frame));
    }
    cm.Finish();
    detections.cameras.push_back(std::move(camera));
  }
  root.Finish();
  return detections;
}

namespace internal {

void WriteCachedImage(const std::filesystem::path& path, const CachedImage& cached) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << kCacheFormat;
  out << YAML::Key << "image_sha256" << YAML::Value << cached.image_sha256;
  out << YAML::Key << "detector" << YAML::Value << YAML::DoubleQuoted << cached.detector_key;
  out << YAML::Key << "image_size" << YAML::Value << YAML::Flow << YAML::BeginSeq << cached.width << cached.height
      << YAML::EndSeq;
  out << YAML::Key << "tags" << YAML::Value;
  EmitTags(out, cached.tags);
  if (!cached.points.empty()) EmitPointDetections(out, cached.points);
  out << YAML::EndMap;
  WriteYamlAtomically(path, out);
}

bool ReadCachedImage(const std::filesystem::path& path, CachedImage* cached) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return false;
  try {
    const YamlFile file = YamlFile::Load(path);
    const YamlMap root = file.RootMap();
    if (root.Get<std::string>("format") != kCacheFormat) return false;
    cached->image_sha256 = root.Get<std::string>("image_sha256");
    cached->detector_key = root.Get<std::string>("detector");
    const auto size = root.Get<std::vector<int>>("image_size");
    if (size.size() != 2) return false;
    cached->width = size[0];
    cached->height = size[1];
    cached->tags = ParseTags(root);
    cached->points = ParsePointDetections(root);
    root.Finish();
    return true;
  } catch (const InputError&) {
    return false;  // a damaged cache file is not the user's input: detect again
  }
}

}  // namespace internal
}  // namespace legtrack
