// The stage programs a pipeline can run, as the runner sees them: how each is named and where its
// output goes (the runner gives every stage its own folder), what it writes there (so a pipeline's
// reference to a stage output is checked before anything runs), and the options and flags the
// program itself declares (`--options-schema`, core/option_schema.h).
#pragma once

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace legtrack {

struct StageTool {
  std::string name;                // "prior build": the program legtrack-prior, its subcommand build
  enum class Out { kFolder, kFile, kNone } out = Out::kFolder;
  std::string out_file;            // kFile: the file's name inside the stage folder ("prior.yaml")
  // What the program writes into its folder (names, '*' matching any part of a name): a pipeline's
  // ${stage}/NAME[/...] must match one. Empty: not checked before the run.
  std::vector<std::string> writes;
  std::string summary;             // one line for listings
  // The flag that continues the program's interrupted run from its staging folder "<out>.partial"
  // (legtrack-track --resume: from its journal's last frame); empty: the program cannot resume.
  std::string resume_flag;
};

// Every stage program, in the order `legtrack-run --list-tools` shows them.
const std::vector<StageTool>& StageTools();
// The tool of that name, or nullptr.
const StageTool* FindStageTool(const std::string& name);
// Whether `name` (the first component of a path inside the stage folder) is one `tool` writes;
// stage.yaml, log.txt and options.yaml (the runner's) always are.
bool ToolWrites(const StageTool& tool, const std::string& name);

// What a program says of itself: `legtrack-<tool> --options-schema` and `--version`.
struct ToolSchema {
  std::filesystem::path program;   // the executable
  std::vector<std::string> words;  // the subcommand words after it
  YAML::Node options;              // the option fields (core/option_schema.h), a sequence
  std::map<std::string, int> flags;  // "--cycles" -> values it takes (0 a switch, -1 any number)
  std::vector<std::string> positionals;  // their names, in order
  std::string version;
};

// Runs the program in `bin` once for its schema and version. InputError naming the program when it
// is missing or answers with something else.
ToolSchema LoadToolSchema(const std::filesystem::path& bin, const StageTool& tool);

}  // namespace legtrack
