// The pose solver of section 2.3 with the prior rows of section 3 (track/pose_solver.h): the
// linearised system against finite differences of the full point-to-ray residual, recovery of a
// known pose from exact correspondences, the sqrt weighting (duplicated correspondences change
// nothing), the minimum-norm solve with an unseen foot, and joint limits held inside the solve.
#include "track/pose_solver.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "model/kinematics.h"
#include "model/model_generator.h"
#include "prior/parzen_prior.h"
#include "sim/rig_generator.h"
#include "tests/jacobian_check.h"

namespace legtrack {
namespace {

constexpr double kDeg = M_PI / 180.0;

const LegModel& Model() {
  static const LegModel model = [] {
    MeshGeneratorOptions mesh;
    mesh.points_around = 16;
    return GenerateLegModel(AnthropometricMeasures{}, mesh);
  }();
  return model;
}

LegPose TruePose() {
  LegPose pose = Model().StandingPose();
  pose.world_from_pelvis = Rigid3d::FromRotationVector(Eigen::Vector3d(0.02, -0.03, 0.4), Eigen::Vector3d(0.1, -0.05, 0.93));
  const double a[kNumJoints] = {25, 4, -6, 35, -8, 5, -12, -3, 5, 12, 9, -4};
  for (int j = 0; j < kNumJoints; ++j) pose.angles(j) = a[j] * kDeg;
  return pose;
}

// Exact correspondences: every `stride`-th mesh edge's midpoint at `pose`, seen by the ring's
// cameras (the ray from a camera centre through the point), cycling through the cameras. Segments
// in `skip` give none.
std::vector<Correspondence> ExactCorrespondences(const LegPose& pose, int stride, const std::vector<int>& skip = {}) {
  const LegModel& model = Model();
  LegState state(model);
  UpdateKinematics(model, pose, &state);
  const Rig rig = GenerateRingRig();
  std::vector<Correspondence> out;
  int k = 0;
  for (const MeshTriangle& t : model.triangles()) {
    if (k++ % stride != 0) continue;
    if (std::find(skip.begin(), skip.end(), t.segment) != skip.end()) continue;
    Correspondence c;
    c.vertex_a = t[0];
    c.vertex_b = t[1];
    c.edge_parameter = 0.3;
    const Eigen::Vector3d X = 0.7 * VertexInWorld(model, state, t[0]) + 0.3 * VertexInWorld(model, state, t[1]);
    c.camera = static_cast<int>(out.size() % rig.cameras.size());
    c.line_in_world = PlueckerLine::FromTwoPoints(rig.cameras[c.camera].CentreInWorld(), X);
    out.push_back(c);
  }
  return out;
}

LegPose Perturbed(const LegPose& pose, double scale) {
  PoseParameters delta;
  delta << 0.05, -0.04, 0.03, 0.03, 0.02, -0.03, 5, -3, 4, -6, 5, -4, 4, 3, -5, 6, -5, 3;
  delta.tail<kNumJoints>() *= kDeg;
  return ApplyPoseStep(pose, scale * delta);
}

ParzenPrior WalkingPrior(const JointAngles& centre) {
  // Samples scattered around `centre`: the kernel mean near it is close to centre.
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.03);
  Eigen::MatrixXd samples(kNumJoints, 200);
  for (int i = 0; i < samples.cols(); ++i) {
    for (int j = 0; j < kNumJoints; ++j) samples(j, i) = centre(j) + noise(rng);
  }
  std::vector<std::string> names(kJointNames.begin(), kJointNames.end());
  return ParzenPrior(names, samples, 0.05);
}

TEST(PoseSolver, LinearSystemIsTheFiniteDifferenceJacobianOfThePointToRayResidual) {
  const LegPose truth = TruePose();
  const std::vector<Correspondence> corr = ExactCorrespondences(truth, 97);
  const LegPose at = Perturbed(truth, 1.0);
  PoseSolver solver(Model());
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
  solver.BuildSystem(corr, nullptr, at, &A, &b);
  ASSERT_EQ(A.rows(), 3 * static_cast<int>(corr.size()));
  // The full residual X(pose (+) delta) x d - m of every correspondence.
  auto residual = [&](const Eigen::VectorXd& delta) {
    LegState state(Model());
    UpdateKinematics(Model(), ApplyPoseStep(at, delta), &state);
    Eigen::VectorXd r(3 * corr.size());
    for (size_t i = 0; i < corr.size(); ++i) {
      const Correspondence& c = corr[i];
      const Eigen::Vector3d X = (1 - c.edge_parameter) * VertexInWorld(Model(), state, c.vertex_a) +
                                c.edge_parameter * VertexInWorld(Model(), state, c.vertex_b);
      r.segment<3>(3 * i) = c.line_in_world.Residual(X);
    }
    return r;
  };
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(kNumPoseParameters);
  const Eigen::MatrixXd numeric =
      test::NumericJacobian(residual, zero, Eigen::VectorXd::Constant(kNumPoseParameters, 1e-6));
  test::ExpectJacobianNear(A, numeric, "d(X x d - m)/d(pose step)", 1e-6);
  EXPECT_LT((b + residual(zero)).norm(), 1e-12) << "b must be minus the residual";
}

TEST(PoseSolver, RecoversAKnownPoseFromExactCorrespondences) {
  const LegPose truth = TruePose();
  const std::vector<Correspondence> corr = ExactCorrespondences(truth, 7);
  LegPose pose = Perturbed(truth, 1.0);
  PoseSolverOptions options;
  options.max_iterations = 30;
  PoseSolver solver(Model(), options);
  const PoseSolveSummary s = solver.Solve(corr, nullptr, &pose);
  EXPECT_TRUE(s.converged) << s.BriefReport();
  EXPECT_EQ(s.rank, kNumPoseParameters);
  EXPECT_LT(s.rms_distance, 1e-8) << s.BriefReport();
  EXPECT_LT((pose.angles - truth.angles).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((pose.world_from_pelvis.translation - truth.world_from_pelvis.translation).norm(), 1e-7);
}

TEST(PoseSolver, DuplicatingEveryCorrespondenceLeavesThePriorConstrainedSolutionUnchanged) {
  const LegPose truth = TruePose();
  const ParzenPrior prior = WalkingPrior(truth.angles + JointAngles::Constant(0.1));
  std::vector<Correspondence> corr = ExactCorrespondences(truth, 11);
  std::vector<Correspondence> twice = corr;
  twice.insert(twice.end(), corr.begin(), corr.end());
  PoseSolverOptions options;
  options.prior_weight = 0.5;  // strong enough that the prior visibly moves the solution
  PoseSolver solver(Model(), options);
  LegPose once_pose = Perturbed(truth, 0.5), twice_pose = once_pose;
  const PoseSolveSummary s1 = solver.Solve(corr, &prior, &once_pose);
  const PoseSolveSummary s2 = solver.Solve(twice, &prior, &twice_pose);
  EXPECT_NEAR(s2.prior_weight, std::sqrt(2.0) * s1.prior_weight, 1e-12);
  EXPECT_LT((once_pose.angles - twice_pose.angles).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((once_pose.world_from_pelvis.translation - twice_pose.world_from_pelvis.translation).norm(), 1e-10);
  // ... and the prior did act: the solution is not the image-only one.
  LegPose image_only = Perturbed(truth, 0.5);
  solver.Solve(corr, nullptr, &image_only);
  EXPECT_GT((image_only.angles - once_pose.angles).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(PoseSolver, AFootNoCameraSeesStaysFiniteWithoutThePriorAndFollowsThePriorWithIt) {
  const LegModel& model = Model();
  const LegPose truth = TruePose();
  const int foot = model.SegmentIndex("foot_r");
  ASSERT_GE(foot, 0);
  const std::vector<Correspondence> corr = ExactCorrespondences(truth, 5, {foot});
  LegPose start = truth;
  start.angles(kAnkleAngleR) += 10 * kDeg;
  start.angles(kSubtalarAngleR) -= 8 * kDeg;

  PoseSolverOptions options;
  options.max_iterations = 20;
  PoseSolver solver(model, options);
  LegPose no_prior = start;
  const PoseSolveSummary s = solver.Solve(corr, nullptr, &no_prior);
  EXPECT_TRUE(no_prior.angles.allFinite());
  EXPECT_EQ(s.rank, kNumPoseParameters - 2) << "ankle and subtalar are unobserved";
  // Minimum norm: the unobserved angles do not move; the rest is recovered.
  EXPECT_NEAR(no_prior.angles(kAnkleAngleR), start.angles(kAnkleAngleR), 1e-9);
  EXPECT_NEAR(no_prior.angles(kSubtalarAngleR), start.angles(kSubtalarAngleR), 1e-9);
  EXPECT_NEAR(no_prior.angles(kKneeAngleR), truth.angles(kKneeAngleR), 1e-6);

  // With a prior centred on the true angles, the foot's angles move to it over repeated solves
  // (each solve moves them by the prior step towards the kernel mean).
  const ParzenPrior prior = WalkingPrior(truth.angles);
  LegPose with_prior = start;
  for (int k = 0; k < 40; ++k) solver.Solve(corr, &prior, &with_prior);
  EXPECT_LT(std::abs(with_prior.angles(kAnkleAngleR) - truth.angles(kAnkleAngleR)), 1.5 * kDeg);
  EXPECT_LT(std::abs(with_prior.angles(kSubtalarAngleR) - truth.angles(kSubtalarAngleR)), 1.5 * kDeg);
}

TEST(PoseSolver, JointLimitsHoldInsideTheSolveWhileTheOtherJointsFit) {
  const LegModel& model = Model();
  LegPose truth = TruePose();
  const JointLimit knee = model.joint_limits()[kKneeAngleL];
  truth.angles(kKneeAngleL) = knee.lower - 8 * kDeg;  // the images show a hyperextended knee
  const std::vector<Correspondence> corr = ExactCorrespondences(truth, 7);
  LegPose pose = Perturbed(truth, 0.3);
  pose.angles(kKneeAngleL) = knee.lower + 5 * kDeg;
  PoseSolverOptions options;
  options.max_iterations = 20;
  PoseSolver solver(model, options);
  const PoseSolveSummary s = solver.Solve(corr, nullptr, &pose);
  EXPECT_GE(pose.angles(kKneeAngleL), knee.lower - 1e-12);
  EXPECT_NEAR(pose.angles(kKneeAngleL), knee.lower, 1e-9) << "held at its limit";
  EXPECT_GE(s.joints_held_at_limits, 1);
  EXPECT_TRUE(model.WithinLimits(pose.angles));
  // The right knee is unaffected by the left knee's limit; the pelvis takes up a little of the left
  // shank's misfit (least squares over the free joints), so the right hip moves by under a degree.
  EXPECT_NEAR(pose.angles(kKneeAngleR), truth.angles(kKneeAngleR), 0.2 * kDeg);
  EXPECT_NEAR(pose.angles(kHipFlexionR), truth.angles(kHipFlexionR), 1.0 * kDeg);

  PoseSolverOptions free_options = options;
  free_options.enforce_joint_limits = false;
  PoseSolver free_solver(model, free_options);
  LegPose free_pose = Perturbed(truth, 0.3);
  free_solver.Solve(corr, nullptr, &free_pose);
  EXPECT_LT(free_pose.angles(kKneeAngleL), knee.lower - 7 * kDeg) << "without limits the images win";
}

TEST(PoseSolver, PelvisRowsAreTheFiniteDifferenceJacobianOfTheTiltAndList) {
  const LegPose truth = TruePose();
  const std::vector<Correspondence> corr = ExactCorrespondences(truth, 97);
  const ParzenPrior prior = WalkingPrior(truth.angles);
  LegPose at = Perturbed(truth, 1.0);  // tilted, listed and turned: the heading's turn matters
  PoseSolverOptions options;
  options.pelvis_list_weight = 0.02;  // both rows, with different weights
  PoseSolver solver(Model(), options);
  solver.SetPelvisReference(truth.world_from_pelvis);
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
  solver.BuildSystem(corr, &prior, at, &A, &b);
  const int n = static_cast<int>(corr.size());
  ASSERT_EQ(A.rows(), 3 * n + kNumJoints + 2) << "image rows, prior rows, then tilt and list";
  const Eigen::Vector2d w = std::sqrt(double(n)) * Eigen::Vector2d(options.pelvis_weight, options.pelvis_list_weight);
  auto lean = [&](const Eigen::VectorXd& delta) {
    return Eigen::VectorXd(w.cwiseProduct(PelvisTiltList(ApplyPoseStep(at, delta).world_from_pelvis.rotation)));
  };
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(kNumPoseParameters);
  const Eigen::MatrixXd numeric =
      test::NumericJacobian(lean, zero, Eigen::VectorXd::Constant(kNumPoseParameters, 1e-6));
  test::ExpectJacobianNear(A.bottomRows(2), numeric, "d(tilt, list)/d(pose step)", 1e-7);
  const Eigen::Vector2d reference = PelvisTiltList(truth.world_from_pelvis.rotation);
  EXPECT_LT((b.tail<2>() - (w.cwiseProduct(reference) - lean(zero))).norm(), 1e-12);
  // Without the prior there are no pelvis rows (the paper's image-only failure case stays so).
  solver.BuildSystem(corr, nullptr, at, &A, &b);
  EXPECT_EQ(A.rows(), 3 * n);
}

TEST(PoseSolver, TiltAndListAreTheUpAxisLeanAboutThePelvisHeading) {
  const Eigen::Matrix3d heading = ExpSO3(Eigen::Vector3d(0, 0, 1.2));
  // Leaning forward by 0.1 rad: about the pelvis's own left axis.
  const Eigen::Vector2d tilt = PelvisTiltList(heading * ExpSO3(Eigen::Vector3d(0, 0.1, 0)));
  EXPECT_NEAR(tilt(0), 0.1, 1e-12);
  EXPECT_NEAR(tilt(1), 0.0, 1e-12);
  // Leaning to the left: about its backward axis.
  const Eigen::Vector2d list = PelvisTiltList(heading * ExpSO3(Eigen::Vector3d(-0.1, 0, 0)));
  EXPECT_NEAR(list(0), 0.0, 1e-12);
  EXPECT_NEAR(list(1), 0.1, 1e-12);
}

TEST(PoseSolver, PelvisRowsKeepThePriorsPullOnTheHipsFromTiltingAPelvisTheImageDoesNotSee) {
  // No correspondence on the pelvis: its rotation against both hips is unobserved, so a prior that
  // wants more hip flexion than the images show tilts the pelvis (the thighs stay where the image has
  // them) unless the pelvis rows hold it.
  const LegModel& model = Model();
  const LegPose truth = TruePose();
  const std::vector<Correspondence> corr = ExactCorrespondences(truth, 5, {model.SegmentIndex("pelvis")});
  JointAngles centre = truth.angles;
  centre(kHipFlexionR) += 8 * kDeg;
  centre(kHipFlexionL) += 8 * kDeg;
  const ParzenPrior prior = WalkingPrior(centre);
  auto tilt_after = [&](double pelvis_weight) {
    PoseSolverOptions options;
    options.max_iterations = 10;
    options.pelvis_weight = pelvis_weight;
    PoseSolver solver(model, options);
    solver.SetPelvisReference(truth.world_from_pelvis);
    LegPose pose = truth;
    for (int k = 0; k < 30; ++k) solver.Solve(corr, &prior, &pose);
    return PelvisTiltList(pose.world_from_pelvis.rotation)(0) - PelvisTiltList(truth.world_from_pelvis.rotation)(0);
  };
  const double free_tilt = tilt_after(0.0), held_tilt = tilt_after(0.01);
  // Free, the pelvis tilts by most of the prior's 8 degrees; held, the rows (weight 0.01, as the prior's)
  // balance the prior's step (0.125 of its pull per solve) at 0.5 (8 - x) = 2 x, x = 1.6 degrees.
  EXPECT_GT(std::abs(free_tilt), 5 * kDeg) << "the prior's pull goes into the tilt";
  EXPECT_LT(std::abs(held_tilt), 1.7 * kDeg) << "held by the pelvis rows";
  EXPECT_LT(std::abs(held_tilt), 0.3 * std::abs(free_tilt));
}

TEST(PoseSolver, BadOptionsNameTheField) {
  PoseSolverOptions options;
  options.prior_step = 0.0;
  try {
    PoseSolver solver(Model(), options);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("PoseSolverOptions.prior_step = 0"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace legtrack
