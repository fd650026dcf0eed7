// The tracker's per-frame loop allocates nothing once its buffers are sized (track/tracker.h): every
// heap allocation of this test binary is counted (malloc, calloc, realloc and posix_memalign are
// replaced, so Eigen's and OpenCV's buffers count as well as operator new's), and Track on a later
// frame of a session rendered in memory allocates at most a few times: the frame result's per-camera
// vector and a few more not yet found (before OpenCV's distance transform and Gaussian blur were
// replaced in the segmentation, about 10,000 per frame; the bound keeps that from coming back).
#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/joints.h"
#include "model/motion.h"
#include "prior/parzen_prior.h"
#include "sim/session_simulator.h"
#include "track/tracker.h"

// The sanitizers bring their own allocator: there the counting is off and the case is skipped.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define LEGTRACK_COUNT_ALLOCATIONS 0
#else
#define LEGTRACK_COUNT_ALLOCATIONS 1
#endif

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

#if LEGTRACK_COUNT_ALLOCATIONS
extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t count, size_t size);
void* __libc_realloc(void* p, size_t size);
void* __libc_memalign(size_t alignment, size_t size);
}

extern "C" {
void* malloc(size_t size) noexcept {
  ++g_allocations;
  return __libc_malloc(size);
}
void* calloc(size_t count, size_t size) noexcept {
  ++g_allocations;
  return __libc_calloc(count, size);
}
void* realloc(void* p, size_t size) noexcept {
  ++g_allocations;
  return __libc_realloc(p, size);
}
int posix_memalign(void** out, size_t alignment, size_t size) noexcept {
  ++g_allocations;
  *out = __libc_memalign(alignment, size);
  return *out != nullptr ? 0 : ENOMEM;
}
}
#endif

namespace legtrack {
namespace {

TEST(TrackerAllocation, TrackingALaterFrameAllocatesAtMostAFewTimes) {
  if (!LEGTRACK_COUNT_ALLOCATIONS) GTEST_SKIP() << "allocations are not counted under a sanitizer";
  ScenarioOptions scenario = ScenarioForPreset(ScenarioPreset::kSmall);
  scenario.num_frames = 8;
  scenario.outputs.calibration = false;
  const SessionScene scene(scenario);
  const int cameras = static_cast<int>(scene.rig().cameras.size());
  std::vector<std::vector<ImageU8>> images(scenario.num_frames, std::vector<ImageU8>(cameras));
  {
    auto workspace = scene.NewWorkspace();
    RenderedView view;
    DisturbanceReport report;
    for (int f = 0; f < scenario.num_frames; ++f) {
      for (int c = 0; c < cameras; ++c) scene.RenderView(c, f, workspace.get(), &view, &images[f][c], &report);
    }
  }
  MotionOptions walk;
  walk.random_seed = 11;
  walk.walking.speed = 1.2;
  const Motion training = GenerateMotion(walk);
  Eigen::MatrixXd samples(kNumJoints, static_cast<Eigen::Index>(training.poses.size()));
  for (size_t i = 0; i < training.poses.size(); ++i) samples.col(static_cast<Eigen::Index>(i)) = training.poses[i].angles;
  const ParzenPrior prior(std::vector<std::string>(kJointNames.begin(), kJointNames.end()), samples, 0.08);

  TrackerOptions options;
  options.num_threads = 2;
  Tracker tracker(scene.subject(), scene.rig(), &prior, options);
  const Motion truth = scene.TruthMotion();
  tracker.Reset(truth.poses[0]);
  std::vector<const ImageU8*> frame(cameras);
  auto track = [&](int f) {
    for (int c = 0; c < cameras; ++c) frame[c] = &images[f][c];
    return tracker.Track(frame);
  };
  for (int f = 0; f < 4; ++f) track(f);  // the first frames size the buffers
  for (int f = 4; f < scenario.num_frames; ++f) {
    const long before = g_allocations.load();
    const FrameResult r = track(f);
    const long allocations = g_allocations.load() - before;
    EXPECT_EQ(r.cameras_used, cameras) << "frame " << f;
    // FrameResult::cameras (the notes of used cameras are empty) and 3-5 more, measured.
    EXPECT_LE(allocations, 16) << "frame " << f;
  }
}

}  // namespace
}  // namespace legtrack
