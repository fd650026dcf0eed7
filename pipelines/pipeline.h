// A pipeline file read, checked as a whole and planned: every stage instance with its command line,
// its resolved options, its input files and the stages it waits for (docs/USER_GUIDE.md
// "Pipelines" describes the file; pipelines/demo.yaml is an example).
//
//   legtrack_pipeline: 1
//   name: demo
//   sets: {runs: {prior: {}, no_prior: {flags: {no-prior: true}}}}   # items a stage runs once for
//   stages:
//     fit:   {tool: fit, options: {session: "${session}", rig: "${session}/rig.yaml", posture: walking}}
//     track: {tool: track, foreach: runs, options: {session: "${session}", init: "${fit}/pose.yaml"}}
//
// A stage: `tool` (the program and its subcommand), `options` (the program's option fields, passed as
// its --config: checked against what the program declares, core/option_schema.h), `inputs` (files
// and folders given by flag, `args` for positional ones; hashed by content), `flags` (other
// command-line values), `foreach` (a set: one instance per item, `${item}` / `${item.KEY}` replaced
// by the item's name and values, the item's own `options` / `inputs` / `flags` merged over the
// stage's), `after` (stages to wait for without using their files). `${stage}[/path]` names a
// stage's output folder (of the same item when both run for one set; in a list, every item's).
// Relative paths are relative to the pipeline file.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "pipelines/stage_tools.h"

namespace legtrack {

// The run folder in planned paths; replaced by the real one when a stage runs, so that hashes do not
// depend on where the run folder is.
inline constexpr const char* kRunDirVariable = "${run}";

struct StageInput {
  std::string name;      // how it is passed: "--session", "args", "options: rig"
  std::string path;      // absolute, or "${run}/<producer>[/...]"
  std::string producer;  // the stage instance writing it, "" for a file from outside
  std::string where;     // its place in the pipeline file
  std::string label;     // "prior=" when written "prior=${track.prior}": on the command line before the path
};

struct PlannedStage {
  std::string name;   // the instance: "track.prior" (stage.item), or the stage's name
  std::string stage;  // "track"
  std::string item;   // "prior", "" without foreach
  const StageTool* tool = nullptr;
  const ToolSchema* schema = nullptr;
  std::string where;                 // the stage's place in the pipeline file
  std::vector<std::string> args;     // after the program and its subcommand, before --config / --out
  std::string options_yaml;          // the resolved options, "" for none given
  std::vector<StageInput> inputs;
  std::vector<std::string> waits_for;  // instances, sorted
};

struct Pipeline {
  std::filesystem::path file;
  std::string name;
  std::string description;
  std::vector<PlannedStage> stages;  // every stage after those it waits for
  std::map<std::string, ToolSchema> schemas;  // by tool name

  const PlannedStage* Find(const std::string& instance) const;
  // Instances matching a name: the instance itself, or every instance of a stage.
  std::vector<std::string> Match(const std::string& name) const;
  // The instances that wait for `instance`, directly or through others (not itself).
  std::vector<std::string> Downstream(const std::string& instance) const;
};

// Reads and checks the whole file (and asks each program for its options, in `bin`): InputError
// listing every problem found, each with its file:line:column, before anything runs.
Pipeline LoadPipeline(const std::filesystem::path& file, const std::filesystem::path& bin);

}  // namespace legtrack
