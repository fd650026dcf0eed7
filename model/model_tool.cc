#include "model/model_tool.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>

#include "core/cli.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/yaml_io.h"
#include "model/kinematics.h"
#include "model/model_io.h"

namespace legtrack {

std::vector<PoseFrame> ReadAnglesCsv(const std::filesystem::path& path) {
  const CsvTable table = ReadNumericCsv(path);
  const int frame_column = table.RequireColumn("frame");
  const int time_column = table.RequireColumn("time");
  std::array<int, kNumPoseParameters> columns{};
  for (int i = 0; i < kNumRootParameters; ++i) columns[i] = table.RequireColumn(std::string(kRootParameterNames[i]));
  for (int j = 0; j < kNumJoints; ++j) columns[kNumRootParameters + j] = table.RequireColumn(std::string(kJointNames[j]));
  std::vector<PoseFrame> frames(table.NumRows());
  for (size_t r = 0; r < table.NumRows(); ++r) {
    const std::vector<double>& row = table.rows[r];
    const double frame = row[frame_column];
    if (frame != std::floor(frame) || frame < 0 || frame > 1e9) {
      ThrowInputError(path.string() + " line " + std::to_string(table.line_numbers[r]) + ", column 'frame'",
                      "frame must be a non-negative integer, got " + FormatDouble(frame));
    }
    frames[r].frame = static_cast<int>(frame);
    frames[r].time = row[time_column];
    for (int i = 0; i < kNumPoseParameters; ++i) frames[r].parameters[i] = row[columns[i]];
  }
  return frames;
}

bool PosedMeshOptions::IsValid(std::string* error) const {
  if (every < 1) {
    if (error) *error = "every must be at least 1";
    return false;
  }
  return true;
}

std::vector<std::filesystem::path> WritePosedMeshes(const LegModel& model, const std::vector<PoseFrame>& frames,
                                                    const std::filesystem::path& out_dir,
                                                    const PosedMeshOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) ThrowInputError("posed mesh options", error);
  std::filesystem::create_directories(out_dir);
  LegState state(model);
  std::vector<std::filesystem::path> written;
  Progress progress("posing", static_cast<int64_t>((frames.size() + options.every - 1) / options.every));
  for (size_t i = 0; i < frames.size(); i += options.every) {
    UpdateKinematics(model, frames[i].parameters, &state);
    PoseVertices(model, &state);
    char name[32];
    std::snprintf(name, sizeof name, "frame_%06d.ply", frames[i].frame);
    const std::filesystem::path path = out_dir / name;
    WritePlyMesh(path, state.vertices_in_world(), model.triangles(), model.vertex_segment(), options.encoding);
    written.push_back(path);
    progress.Advance();
  }
  progress.Finish();
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "program" << YAML::Value << VersionString();
  out << YAML::Key << "model" << YAML::Value << model.name();
  out << YAML::Key << "every" << YAML::Value << options.every;
  out << YAML::Key << "encoding" << YAML::Value << PlyEncodingToString(options.encoding);
  out << YAML::Key << "frames_in" << YAML::Value << frames.size();
  out << YAML::Key << "meshes_written" << YAML::Value << written.size();
  out << YAML::Key << "frame" << YAML::Value << "world (z up, floor z = 0), metres";
  out << YAML::EndMap;
  WriteYamlAtomically(out_dir / "pose_meshes.yaml", out);
  return written;
}

std::filesystem::path WriteGeneratedModel(const std::filesystem::path& yaml_path, const std::string& name,
                                          const AnthropometricMeasures& measures,
                                          const MeshGeneratorOptions& mesh_options, PlyEncoding encoding) {
  LegModelDefinition definition = GenerateLegModelDefinition(measures, mesh_options);
  definition.name = name;
  const LegModel model = LegModel::FromDefinition(std::move(definition), "generated model");
  return WriteLegModel(yaml_path, model, encoding);
}

}  // namespace legtrack
