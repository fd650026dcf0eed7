#include "render/chart_plot.h"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <memory>
#include <string>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/log.h"
#include "core/process.h"
#include "core/text.h"

namespace legtrack {
namespace fs = std::filesystem;
namespace {

constexpr const char* kPlotter = "legtrack-plot";
constexpr int kMissingPackages = 3;  // legtrack-plot's exit code without matplotlib or PyYAML

bool IsExecutable(const fs::path& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec) && ::access(path.c_str(), X_OK) == 0;
}

// Once per process: the pictures are not drawn, and why.
void WarnNotDrawn(const std::string& why) {
  static std::atomic<bool> warned{false};
  if (warned.exchange(true)) return;
  LogWarning("the pictures are not drawn (" + why +
             "); their chart specs (*.chart.yaml) are written in their place. Install Debian's python3, "
             "python3-matplotlib and python3-yaml (scripts/install-deps.sh), or set LEGTRACK_PLOT to a "
             "legtrack-plot; a spec is drawn later with: legtrack-plot SPEC.chart.yaml OUT.png");
}

}  // namespace

fs::path FindLegtrackPlot() {
  if (const char* env = std::getenv("LEGTRACK_PLOT"); env != nullptr && *env != '\0') return fs::path(env);
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && IsExecutable(self.parent_path() / kPlotter)) return self.parent_path() / kPlotter;
  const char* path = std::getenv("PATH");
  for (const std::string& dir : SplitTrimmed(path ? path : "", ':')) {
    if (!dir.empty() && IsExecutable(fs::path(dir) / kPlotter)) return fs::path(dir) / kPlotter;
  }
  return {};
}

bool PlotLineCharts(const std::vector<ChartPicture>& pictures) {
  std::vector<std::string> specs;
  for (const ChartPicture& p : pictures) specs.push_back(LineChartYaml(p.chart));  // every chart checked first
  if (pictures.empty()) return true;
  const fs::path program = FindLegtrackPlot();
  // The specs and pictures are written to their writers' temporaries: legtrack-plot reads and
  // writes those, and the writers' Commit() renames them (at the transaction's, when one is open).
  std::vector<std::unique_ptr<AtomicFileWriter>> spec_files, png_files;
  std::vector<std::string> argv = {program.string()};
  for (size_t i = 0; i < pictures.size(); ++i) {
    spec_files.push_back(std::make_unique<AtomicFileWriter>(ChartSpecPath(pictures[i].png)));
    spec_files.back()->stream() << specs[i];
    spec_files.back()->stream().flush();
    png_files.push_back(std::make_unique<AtomicFileWriter>(pictures[i].png, /*binary=*/true));
    argv.push_back(spec_files.back()->temporary_path().string());
    argv.push_back(png_files.back()->temporary_path().string());
  }
  bool drawn = false;
  if (program.empty()) {
    WarnNotDrawn(std::string(kPlotter) + " is not beside this program nor on PATH");
  } else {
    const ProcessResult run = RunProcess(argv);
    if (!run.started) {
      WarnNotDrawn(program.string() + " cannot start: " + run.start_error);
    } else if (run.exit_code == kMissingPackages) {
      WarnNotDrawn(Trim(run.err));
    } else if (run.exit_code != 0) {
      ThrowInputError(pictures.front().png.string(),
                      program.string() + " failed (exit code " + std::to_string(run.exit_code) + "): " + Trim(run.err),
                      "Nothing was written; run legtrack-plot on the chart spec to see more");
    } else {
      drawn = true;
    }
  }
  for (auto& spec : spec_files) spec->Commit();
  if (drawn) {
    for (size_t i = 0; i < png_files.size(); ++i) {
      std::error_code ec;
      if (fs::file_size(png_files[i]->temporary_path(), ec) == 0 || ec) {
        ThrowInputError(pictures[i].png.string(), program.string() + " exited 0 but wrote no picture",
                        "Nothing was written; run legtrack-plot on the chart spec to see more");
      }
    }
    for (auto& png : png_files) png->Commit();
  }
  return drawn;
}

}  // namespace legtrack
