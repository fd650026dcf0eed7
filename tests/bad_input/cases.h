// The bad-input suite's case type and its tables (one function per table, cases_*.cc).
#pragma once

#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "tests/bad_input/harness.h"

namespace legtrack::bad_input {

// One run of a tool on bad input: what it is given and what must come out.
struct Case {
  std::string name = {};  // readable, [A-Za-z0-9_]
  std::string tool = {};  // e.g. "legtrack-model"
  std::string args = {};  // path fields {d} (the case's folder) and {o} (the output location)
  std::vector<Step> setup = {};  // the files the case writes first (inputs under {d}/in)
  int exit = 2;
  std::vector<std::string> expect = {};  // substrings of stderr ({d}, {o} filled in): the file, the place
  std::vector<std::string> forbid = {};  // substrings stderr must not have (besides the harness's own list)
  std::string o = "{d}/out";        // the output location ({o})
  // Paths (relative to {d}, prefixes) that may appear or change; everything else below {d} must be as
  // the setup left it (nothing written, nothing half-written, no temporary left).
  std::vector<std::string> allow = {};
  double timeout = 30;
};

inline Case NewCase(std::string name, std::string tool, std::string args, std::vector<Step> setup) {
  Case c;
  c.name = std::move(name);
  c.tool = std::move(tool);
  c.args = std::move(args);
  c.setup = std::move(setup);
  return c;
}

// `first` and then `rest`: a case's file first among the substrings it expects.
inline std::vector<std::string> Prepend(std::string first, const std::vector<std::string>& rest) {
  std::vector<std::string> all = {std::move(first)};
  all.insert(all.end(), rest.begin(), rest.end());
  return all;
}

// gtest prints a parameter by this (the case's name, not its bytes).
inline void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

// Thrown by a step that needs the shared data when it is absent: the case is skipped.
struct SkipCase {
  std::string why = {};
};
// A file of the shared data folder (../shared/data) copied to `rel`, edited; skips when absent.
Step CopyShared(std::string rel, std::string shared, Edit edit = nullptr);

// Runs a case in fresh folders and reports it (harness.h Report).
void RunCase(const Case& c);

// The tables.
std::vector<Case> CalibrateCases();
std::vector<Case> ConvertCases();
std::vector<Case> ModelCases();
std::vector<Case> PriorCases();
std::vector<Case> SimulateCases();
// Generated over every command of commands.cc: each input missing, empty, a folder, garbage,
// truncated or another kind of file; the output location a file, a folder, under a file.
std::vector<Case> CorruptInputCases();
std::vector<Case> OutputLocationCases();

// A valid run of a tool: the commands the generated tables corrupt.
struct Input {
  std::string rel = {};   // below {d}, e.g. "in/model.yaml"
  std::string kind = {};  // yaml, csv, trc, mot, png, ply
  std::string yaml_kind = "";  // for yaml: target, rig, model, prior, scenario, detections
};
struct Command {
  std::string name = {};
  std::string tool = {};
  std::string args = {};  // the output at {o} (out_folder) or {o}/<main>
  std::vector<Step> setup = {};
  std::vector<Input> inputs = {};
  bool out_folder = false;
  std::string main = {};    // file outputs: the main file's name in {o}
  std::string beside = {};  // a second output file's name in {o} ("" = none)
  bool existing_folder_ok = false;  // an existing folder of the user's at {o} is a valid place
};
inline void PrintTo(const Command& c, std::ostream* os) { *os << c.name; }
const std::vector<Command>& Commands();
const Command& CommandNamed(const std::string& name);

}  // namespace legtrack::bad_input
