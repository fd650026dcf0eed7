// One round of the scan fit on fixed matches: Ceres, point-to-plane rows with a Huber loss, the shape
// priors (model/scan_fit_internal.h SolveRound).
#include <ceres/ceres.h>

#include <cmath>
#include <memory>
#include <utility>

#include "model/scan_fit_internal.h"

namespace legtrack::internal {
namespace {

constexpr int kRoot = kNumRootParameters;
// Shape parameters stay within these factors of the model's reference values.
constexpr double kMinShapeFactor = 0.5;
constexpr double kMaxShapeFactor = 2.0;

// The parameter blocks and the kinematics cache every cost function reads: UpdateKinematics runs
// once per evaluation point (Ceres' EvaluationCallback), not once per residual.
class SharedKinematics : public ceres::EvaluationCallback {
 public:
  SharedKinematics(const LegModel& model, FitState* fit) : model_(model), fit_(fit), state_(model) {
    root_ = fit->pose.head<kRoot>();
    joints_ = fit->pose.tail<kNumJoints>();
    Update();
  }
  void PrepareForEvaluation(bool, bool new_evaluation_point) override {
    if (new_evaluation_point) Update();
  }
  double* root() { return root_.data(); }
  double* joints() { return joints_.data(); }
  double* shape() { return fit_->shape.data(); }
  const LegModel& model() const { return model_; }
  const LegState& state() const { return state_; }
  void Store() const {
    fit_->pose.head<kRoot>() = root_;
    fit_->pose.tail<kNumJoints>() = joints_;
  }

 private:
  void Update() {
    PoseParameters pose;
    pose << root_, joints_;
    UpdateKinematics(model_, pose, fit_->shape, &state_);
  }
  const LegModel& model_;
  FitState* fit_;
  LegState state_;
  Eigen::Matrix<double, kRoot, 1> root_;
  Eigen::Matrix<double, kNumJoints, 1> joints_;
};

// r = n . (p(pose, shape) - s): the scan point's distance to the matched triangle's plane, the
// triangle's point p moving with the model and its normal n held for the round.
class PointToPlaneCost : public ceres::CostFunction {
 public:
  PointToPlaneCost(const SharedKinematics* shared, const SurfaceMatch& match, const Eigen::Vector3d& scan_point)
      : shared_(shared), segment_(match.segment), q_(match.point_in_segment), n_(match.normal), s_(scan_point) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(kRoot);
    mutable_parameter_block_sizes()->push_back(kNumJoints);
    mutable_parameter_block_sizes()->push_back(shared->model().num_shape_parameters());
  }
  bool Evaluate(double const* const*, double* residuals, double** jacobians) const override {
    const LegModel& model = shared_->model();
    const LegState& state = shared_->state();
    if (!jacobians) {
      residuals[0] = n_.dot(SegmentPointInWorld(model, state, segment_, q_) - s_);
      return true;
    }
    Eigen::Vector3d p;
    PointPoseJacobian J;
    LinearizeSegmentPoint(model, state, segment_, q_, RootJacobian::kStoredParameters, &p, &J);
    residuals[0] = n_.dot(p - s_);
    const Eigen::Matrix<double, 1, kNumPoseParameters> row = n_.transpose() * J;
    if (jacobians[0]) Eigen::Map<Eigen::Matrix<double, 1, kRoot>>{jacobians[0]} = row.head<kRoot>();
    if (jacobians[1]) Eigen::Map<Eigen::Matrix<double, 1, kNumJoints>>{jacobians[1]} = row.tail<kNumJoints>();
    if (jacobians[2]) {
      thread_local Eigen::MatrixXd shape_jacobian;
      const int ns = model.num_shape_parameters();
      if (shape_jacobian.rows() != 3 || shape_jacobian.cols() != ns) shape_jacobian.resize(3, ns);
      ShapeJacobianSegmentPoint(model, state, segment_, q_, shape_jacobian);
      Eigen::Map<Eigen::RowVectorXd>(jacobians[2], ns) = n_.transpose() * shape_jacobian;
    }
    return true;
  }

 private:
  const SharedKinematics* shared_;
  int segment_;
  Eigen::Vector3d q_, n_, s_;
};

// Linear residuals A x - b on one parameter block: the shape priors, the joint angles' pull.
class LinearCost : public ceres::CostFunction {
 public:
  LinearCost(Eigen::MatrixXd A, Eigen::VectorXd b) : A_(std::move(A)), b_(std::move(b)) {
    set_num_residuals(static_cast<int>(A_.rows()));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(A_.cols()));
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const Eigen::Map<const Eigen::VectorXd> x(parameters[0], A_.cols());
    Eigen::Map<Eigen::VectorXd>(residuals, A_.rows()) = A_ * x - b_;
    if (jacobians && jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(jacobians[0], A_.rows(),
                                                                                          A_.cols()) = A_;
    }
    return true;
  }

 private:
  Eigen::MatrixXd A_;
  Eigen::VectorXd b_;
};

// Left/right pairs of shape parameters (segments named <x>_r and <x>_l).
std::vector<std::pair<int, int>> SymmetricPairs(const LegModel& model) {
  std::vector<std::pair<int, int>> pairs;
  for (int k = 0; k < model.num_segments(); ++k) {
    const std::string& name = model.segment_name(k);
    const int r = model.segment_data(k).shape_index;
    if (r < 0 || name.size() < 2 || name.compare(name.size() - 2, 2, "_r") != 0) continue;
    const int left = model.SegmentIndex(name.substr(0, name.size() - 2) + "_l");
    if (left < 0 || model.segment_data(left).shape_index < 0) continue;
    const int l = model.segment_data(left).shape_index;
    pairs.emplace_back(r, l);
    pairs.emplace_back(r + 1, l + 1);
  }
  return pairs;
}

// The priors' rows, scaled by sqrt(number of points) so each acts like a residual of
// weight x relative change on every point (ScanFitOptions).
ceres::CostFunction* ShapePriors(const LegModel& model, const FitState& fit, const ScanFitOptions& options,
                                 int num_points) {
  const auto pairs = SymmetricPairs(model);
  const int ns = model.num_shape_parameters();
  const double root_n = std::sqrt(static_cast<double>(std::max(1, num_points)));
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(static_cast<int>(pairs.size()) + ns, ns);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(A.rows());
  const Eigen::VectorXd& ref = model.reference_shape();
  for (size_t i = 0; i < pairs.size(); ++i) {
    const double w = root_n * options.symmetry_weight / ref[pairs[i].first];
    A(i, pairs[i].first) = w;
    A(i, pairs[i].second) = -w * ref[pairs[i].first] / ref[pairs[i].second];
  }
  for (int j = 0; j < ns; ++j) {
    const double w = root_n * options.start_weight / fit.start_shape[j];
    A(pairs.size() + j, j) = w;
    b[pairs.size() + j] = w * fit.start_shape[j];
  }
  return new LinearCost(std::move(A), std::move(b));
}

// The joint angles pulled towards the standing pose (zero), weight options.pose_weight m/rad per point.
ceres::CostFunction* PosePrior(const ScanFitOptions& options, int num_points) {
  const double w = std::sqrt(static_cast<double>(std::max(1, num_points))) * options.pose_weight;
  return new LinearCost(w * Eigen::MatrixXd::Identity(kNumJoints, kNumJoints), Eigen::VectorXd::Zero(kNumJoints));
}

void SetBounds(const LegModel& model, SharedKinematics* shared, ceres::Problem* problem) {
  for (int j = 0; j < kNumJoints; ++j) {
    problem->SetParameterLowerBound(shared->joints(), j, model.joint_limits()[j].lower);
    problem->SetParameterUpperBound(shared->joints(), j, model.joint_limits()[j].upper);
  }
  for (int i = 0; i < model.num_shape_parameters(); ++i) {
    problem->SetParameterLowerBound(shared->shape(), i, kMinShapeFactor * model.reference_shape()[i]);
    problem->SetParameterUpperBound(shared->shape(), i, kMaxShapeFactor * model.reference_shape()[i]);
  }
}

}  // namespace

double HuberRho(double distance, double scale) {
  const double s = distance * distance;
  return s <= scale * scale ? s : 2.0 * scale * std::abs(distance) - scale * scale;
}

RoundOutcome SolveRound(const LegModel& model, const PreparedScan& scan, const std::vector<SurfaceMatch>& matches,
                        FitStage stage, const ScanFitOptions& options, int threads, FitState* fit) {
  // Joint angles inside their limits and the shape inside its bounds before Ceres checks them.
  fit->pose.tail<kNumJoints>() = model.ClampToLimits(fit->pose.tail<kNumJoints>());
  fit->shape = fit->shape.cwiseMax(kMinShapeFactor * model.reference_shape())
                   .cwiseMin(kMaxShapeFactor * model.reference_shape());
  SharedKinematics shared(model, fit);
  ceres::HuberLoss loss(options.huber_scale);
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = &shared;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (const SurfaceMatch& m : matches) {
    problem.AddResidualBlock(new PointToPlaneCost(&shared, m, scan.points[m.scan_index]), &loss, shared.root(),
                             shared.joints(), shared.shape());
  }
  problem.AddResidualBlock(ShapePriors(model, *fit, options, static_cast<int>(matches.size())), nullptr,
                           shared.shape());
  if (options.pose_weight > 0.0) {
    problem.AddResidualBlock(PosePrior(options, static_cast<int>(matches.size())), nullptr, shared.joints());
  }
  SetBounds(model, &shared, &problem);
  if (stage == FitStage::kRigid) problem.SetParameterBlockConstant(shared.joints());
  if (stage != FitStage::kShape) problem.SetParameterBlockConstant(shared.shape());

  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = options.solver_iterations;
  solver.num_threads = threads;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  shared.Store();
  RoundOutcome outcome;
  outcome.cost = summary.final_cost;
  outcome.iterations = static_cast<int>(summary.iterations.size()) - 1;
  return outcome;
}

}  // namespace legtrack::internal
