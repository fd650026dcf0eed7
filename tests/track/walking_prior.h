// A walking prior for the tracker's tests: two walks of the motion generator at other seeds and a
// slower speed than the simulator's session (never the tracked motion), as a prior file in `folder`.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "model/motion.h"
#include "model/motion_io.h"
#include "prior/kernel_width.h"
#include "prior/prior_file.h"
#include "prior/training_set.h"

namespace legtrack::test {

// Writes <folder>/walk<seed>.csv for seeds 11 and 12 and <folder>/prior.yaml (kernel width by the
// paper's rule); returns the prior's path.
inline std::filesystem::path WriteWalkingPrior(const std::filesystem::path& folder) {
  std::vector<std::filesystem::path> trials;
  for (uint64_t seed : {11, 12}) {
    MotionOptions m;
    m.random_seed = seed;
    m.walking.speed = 1.2;
    trials.push_back(folder / ("walk" + std::to_string(seed) + ".csv"));
    WriteMotionCsv(trials.back(), GenerateMotion(m));
  }
  const TrainingSet set = BuildTrainingSet(trials, TrainingSetOptions{});
  const std::filesystem::path prior = folder / "prior.yaml";
  WritePrior(prior, set, ComputeNearestNeighborStatistics(set.samples).max, SigmaRule::kMaxNearestNeighbor, {});
  return prior;
}

}  // namespace legtrack::test
