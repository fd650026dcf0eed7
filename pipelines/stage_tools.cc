#include "pipelines/stage_tools.h"

#include <fnmatch.h>

#include <sstream>

#include "core/error.h"
#include "core/process.h"
#include "core/text.h"

namespace legtrack {

namespace {

using Out = StageTool::Out;

std::vector<std::string> Words(const std::string& name) {
  std::istringstream in(name);
  std::vector<std::string> words;
  for (std::string w; in >> w;) words.push_back(w);
  return words;
}

}  // namespace

const std::vector<StageTool>& StageTools() {
  static const std::vector<StageTool> tools = {
      {"model generic", Out::kFile, "model.yaml", {"model.yaml", "model.ply"}, "a generic leg model for a height"},
      {"model measured", Out::kFile, "subject.yaml", {"subject.yaml", "subject.ply"},
       "a subject's leg model from body measures"},
      {"model pose", Out::kFolder, "", {"angles.csv", "angles.mot", "*.ply", "pose_meshes.yaml", "poses.png"},
       "a model posed through a motion: angles and meshes"},
      {"prior build", Out::kFile, "prior.yaml", {"prior.yaml", "prior.samples.csv"},
       "a Parzen prior from joint-angle recordings"},
      {"prior info", Out::kNone, "", {}, "a prior's summary (in the stage's log.txt)"},
      {"prior eval", Out::kFile, "eval.csv", {"eval.csv"}, "a prior's log-density of recorded poses"},
      {"prior sample", Out::kFile, "samples.csv", {"samples.csv"}, "poses drawn from a prior"},
      {"calibrate make-target cube", Out::kFile, "cube.yaml", {"cube.yaml", "cube_*.png"},
       "a printable AprilTag cube"},
      {"calibrate", Out::kFile, "rig.yaml", {"rig.yaml", "rig_*"}, "a rig calibrated from target views"},
      {"calibrate compare", Out::kFile, "compare.yaml", {"compare.yaml"}, "a rig against a reference rig"},
      {"calibrate import", Out::kFile, "rig.yaml", {"rig.yaml"}, "a rig imported from another tool's file"},
      {"simulate", Out::kFolder, "",
       {"session.yaml", "rig.yaml", "scenario.yaml", "simulation.yaml", "preview.png", "calibration", "markers",
        "truth", "*"},
       "a synthetic lab session with its ground truth"},
      {"convert", Out::kFolder, "", {"*.mot", "*.csv", "*.png", "*.yaml", "*.ply"},
       "marker recordings to joint angles, a training set and a prior"},
      {"fit", Out::kFolder, "",
       {"pose.yaml", "fit.yaml", "subject.yaml", "subject.ply", "overlays", "warnings.txt", "*.png"},
       "the subject model and the first pose"},
      {"track", Out::kFolder, "",
       {"angles.csv", "angles.mot", "diagnostics.csv", "overlays", "track.yaml", "warnings.txt", "*.mp4",
        "*.avi"},
       "the legs tracked through a session", "--resume"},
      {"evaluate", Out::kFolder, "",
       {"evaluation.md", "evaluation.yaml", "evaluation.csv", "errors_*.csv", "errors_*.png", "knees.png", "*.png",
        "*.chart.yaml"},
       "tracked motions against a reference"},
  };
  return tools;
}

const StageTool* FindStageTool(const std::string& name) {
  for (const StageTool& t : StageTools()) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

bool ToolWrites(const StageTool& tool, const std::string& name) {
  if (name == "stage.yaml" || name == "log.txt" || name == "options.yaml") return true;
  if (tool.writes.empty()) return tool.out != Out::kNone;
  for (const std::string& pattern : tool.writes) {
    if (fnmatch(pattern.c_str(), name.c_str(), 0) == 0) return true;
  }
  return false;
}

ToolSchema LoadToolSchema(const std::filesystem::path& bin, const StageTool& tool) {
  ToolSchema schema;
  std::vector<std::string> words = Words(tool.name);
  schema.program = bin / ("legtrack-" + words.front());
  schema.words.assign(words.begin() + 1, words.end());
  const std::string what = "legtrack-" + tool.name;
  if (!std::filesystem::exists(schema.program)) {
    ThrowInputError(schema.program.string(), "the stage program " + what + " is not there",
                    "Build the project (make build), or give the folder of the programs with --bin");
  }
  std::vector<std::string> argv = {schema.program.string()};
  argv.insert(argv.end(), schema.words.begin(), schema.words.end());
  argv.push_back("--options-schema");
  int code = 0;
  std::string err;
  const std::string text = RunAndCapture(argv, &code, &err);
  YAML::Node doc;
  try {
    doc = YAML::Load(text);
  } catch (const YAML::Exception&) {
  }
  if (code != 0 || !doc.IsMap() || !doc["legtrack_options_schema"]) {
    ThrowInputError(what + " --options-schema",
                    "the program did not describe its options (exit " + std::to_string(code) + "): " +
                        Trim(err.substr(0, 300)),
                    "Rebuild the project (make build): the programs and legtrack-run must come from one build");
  }
  schema.options = doc["options"];
  for (const YAML::Node& f : doc["flags"]) {
    const std::string name = f["name"].as<std::string>();
    schema.flags[name] = f["values"].as<int>();
    if (f["positional"] && f["positional"].as<bool>()) schema.positionals.push_back(name);
  }
  if (doc["version"]) {  // one run of the program for both
    schema.version = doc["version"].as<std::string>();
  } else {
    std::vector<std::string> version_argv = {schema.program.string(), "--version"};
    schema.version = Trim(RunAndCapture(version_argv, &code));
  }
  return schema;
}

}  // namespace legtrack
