#include "pipelines/snakemake_export.h"

#include <set>
#include <sstream>

namespace legtrack {

namespace fs = std::filesystem;

namespace {

// A Python string literal (Snakemake reads the Snakefile as Python); braces doubled, since rule
// strings are formatted.
std::string Quoted(const std::string& text, bool double_braces = true) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '\\' || c == '"') out += '\\';
    if (double_braces && (c == '{' || c == '}')) out += c;
    out += c;
  }
  return out + "\"";
}

std::string DoubledBraces(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '{' || c == '}') out += c;
    out += c;
  }
  return out;
}

// The shell's single quotes around a word (for the rule's command line).
std::string ShellWord(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string RuleName(const std::string& instance) {
  std::string name = "stage_";
  for (char c : instance) name += (c == '.' || c == '-') ? '_' : c;
  return name;
}

std::string DoneFile(const std::string& instance) { return std::string(kSnakemakeDoneFolder) + "/" + instance + ".done"; }

}  // namespace

std::string SnakemakeWorkflow(const Pipeline& pipeline, const fs::path& run_dir, const fs::path& bin,
                              const fs::path& runner) {
  const fs::path run = fs::absolute(run_dir).lexically_normal();
  std::ostringstream out;
  out << "# Written by legtrack-run --export snakemake from " << pipeline.file.string() << ".\n"
      << "# Run: snakemake --snakefile " << (run / kSnakefileName).string() << " --cores N\n"
      << "# (on a cluster, with an executor: e.g. --cluster 'sbatch -c 2' --jobs 100, or a --profile).\n"
      << "# Each rule runs one stage through legtrack-run --stage, into the same stage folder and stamp as\n"
      << "# legtrack-run itself: a rule Snakemake starts for a stage whose hash is unchanged skips it.\n"
      << "# Re-export after editing the pipeline's stages; a change of options needs no re-export.\n\n"
      << "workdir: " << Quoted(run.string()) << "\n\n";
  const std::string runner_call = ShellWord(runner.string()) + " " + ShellWord(pipeline.file.string()) + " --out " +
                                  ShellWord(run.string()) + " --bin " + ShellWord(fs::absolute(bin).string());
  out << "rule all:\n    input:\n        " << Quoted(DoneFile("report")) << "\n\n";
  // Last, legtrack-run over the whole pipeline: every stage unchanged by then, it writes run.yaml and
  // the report.
  out << "rule report:\n    input:\n";
  for (const PlannedStage& s : pipeline.stages) out << "        " << Quoted(DoneFile(s.name)) << ",\n";
  out << "    output:\n        " << Quoted(DoneFile("report")) << "\n";
  out << "    shell:\n        " << Quoted(DoubledBraces(runner_call) + " && touch {output}", false) << "\n\n";
  for (const PlannedStage& s : pipeline.stages) {
    out << "rule " << RuleName(s.name) << ":\n    input:\n        " << Quoted(pipeline.file.string()) << ",\n";
    std::set<std::string> outside;
    for (const StageInput& in : s.inputs) {
      if (in.producer.empty()) outside.insert(in.path);
    }
    for (const std::string& path : outside) out << "        " << Quoted(path) << ",\n";
    for (const std::string& w : s.waits_for) out << "        " << Quoted(DoneFile(w)) << ",\n";
    out << "    output:\n        " << Quoted(DoneFile(s.name)) << "\n";
    const std::string command = runner_call + " --stage " + ShellWord(s.name);
    out << "    shell:\n        " << Quoted(DoubledBraces(command) + " && touch {output}", false) << "\n\n";
  }
  return out.str();
}

}  // namespace legtrack
