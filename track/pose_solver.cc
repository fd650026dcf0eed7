#include "track/pose_solver.h"

#include <Eigen/Householder>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

#include "core/error.h"
#include "core/option_fields.h"
#include "core/text.h"
#include "prior/parzen_prior.h"

namespace legtrack {
namespace {

std::string FormatFixed(double value, int digits) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(digits);
  out << value;
  return out.str();
}

constexpr int kCols = kNumPoseParameters;  // 18
// Rows folded into the triangular factor per Householder QR: the factor's 18 rows plus this many
// new ones, in a fixed-size matrix so that no call allocates (a blocked, sequential QR: the result is
// the R factor and Q^T b of the whole stacked system, as one QR of it would give, up to row signs).
constexpr int kBlockRows = 96;
constexpr int kStackRows = kCols + kBlockRows;
using StackMatrix = Eigen::Matrix<double, Eigen::Dynamic, kCols + 1, Eigen::ColMajor, kStackRows, kCols + 1>;
using Matrix18d = Eigen::Matrix<double, kCols, kCols>;
using Vector18d = Eigen::Matrix<double, kCols, 1>;

// The upper-triangular factor [R | c] of the system rows seen so far.
class TriangularAccumulator {
 public:
  TriangularAccumulator() : stack_(kStackRows, kCols + 1) {}
  void Reset() {
    stack_.topRows<kCols>().setZero();
    pending_ = 0;
  }
  // Appends one row (a . delta = b).
  void AddRow(const Eigen::Matrix<double, 1, kCols>& a, double b) {
    if (pending_ == kBlockRows) Fold();
    const int row = kCols + pending_;
    stack_.row(row).head<kCols>() = a;
    stack_(row, kCols) = b;
    ++pending_;
  }
  // R (18 x 18, upper triangular) and c with |A x - b|^2 = |R x - c|^2 + const.
  void Finish(Matrix18d* R, Vector18d* c) {
    Fold();
    *R = stack_.topLeftCorner<kCols, kCols>().triangularView<Eigen::Upper>();
    *c = stack_.block<kCols, 1>(0, kCols);
  }

 private:
  void Fold() {
    if (pending_ == 0) return;
    qr_.compute(stack_.topRows(kCols + pending_));
    stack_.topRows<kCols>() = qr_.matrixQR().topRows<kCols>().triangularView<Eigen::Upper>();
    pending_ = 0;
  }
  StackMatrix stack_;  // kStackRows rows always: the first 18 hold [R | c], then the pending rows
  Eigen::HouseholderQR<StackMatrix> qr_{kStackRows, kCols + 1};
  int pending_ = 0;
};

}  // namespace

void VisitFields(PoseSolverOptions& o, OptionVisitor& v) {
  v.Field({"max_iterations", "Fixed-point iterations (re-linearisations) per pose update", kNoFlag}, &o.max_iterations);
  v.Field({"angle_tolerance", "Stop when the largest joint-angle update is below this, rad", kNoFlag},
          &o.angle_tolerance);
  v.Field({"translation_tolerance", "... and the pelvis translation update below this, m", kNoFlag},
          &o.translation_tolerance);
  v.Field({"prior_weight", "Prior rows' weight against the image rows, m/rad (times sqrt(correspondences))"},
          &o.prior_weight);
  v.Field({"prior_step", "tau / sigma^2 of the prior step (the paper's 0.125)", kNoFlag}, &o.prior_step);
  v.Field({"enforce_joint_limits", "Hold joints at the model's limits inside the solve", kNoFlag},
          &o.enforce_joint_limits);
  v.Field({"rank_threshold", "Relative QR pivot below which a direction is unobserved (minimum norm)", kNoFlag},
          &o.rank_threshold);
  v.Field({"max_angle_step", "Largest joint-angle change per iteration, rad", kNoFlag}, &o.max_angle_step);
  v.Field({"max_translation_step", "Largest pelvis translation per iteration, m", kNoFlag}, &o.max_translation_step);
}

void PoseSolverOptions::Validate() const {
  auto fail = [](const char* field, const auto& value, const char* rule) {
    std::ostringstream where;
    where << "PoseSolverOptions." << field << " = " << value;
    ThrowInputError(where.str(), rule);
  };
  auto positive = [](double x) { return x > 0.0 && std::isfinite(x); };
  if (max_iterations < 1) fail("max_iterations", max_iterations, "must be >= 1");
  if (!positive(angle_tolerance)) fail("angle_tolerance", angle_tolerance, "must be a finite number > 0 (rad)");
  if (!positive(translation_tolerance)) {
    fail("translation_tolerance", translation_tolerance, "must be a finite number > 0 (m)");
  }
  if (!(prior_weight >= 0.0) || !std::isfinite(prior_weight)) {
    fail("prior_weight", prior_weight, "must be a finite number >= 0 (m/rad)");
  }
  if (!(prior_step > 0.0 && prior_step <= 1.0)) fail("prior_step", prior_step, "must be in (0, 1]");
  if (!(rank_threshold > 0.0 && rank_threshold < 1.0)) fail("rank_threshold", rank_threshold, "must be in (0, 1)");
  if (!positive(max_angle_step)) fail("max_angle_step", max_angle_step, "must be a finite number > 0 (rad)");
  if (!positive(max_translation_step)) {
    fail("max_translation_step", max_translation_step, "must be a finite number > 0 (m)");
  }
}

std::string PoseSolveSummary::BriefReport() const {
  std::ostringstream out;
  out << CountOf(iterations, "iteration") << (converged ? " (converged)" : " (not converged)") << ", "
      << CountOf(num_correspondences, "correspondence") << ", rank " << rank << ", rms "
      << FormatFixed(rms_distance * 1000.0, 3) << " mm";
  if (prior_weight > 0.0) out << ", prior pull " << FormatFixed(prior_pull, 4) << " rad";
  if (joints_held_at_limits > 0) out << ", " << CountOf(joints_held_at_limits, "joint") << " at limits";
  return out.str();
}

LegPose ApplyPoseStep(const LegPose& pose, const PoseParameters& delta) {
  LegPose out;
  const Rigid3d moved = ExpSE3(delta.head<6>()) * pose.world_from_pelvis;
  // Back through the rotation vector: the stored rotation stays exactly a rotation.
  out.world_from_pelvis = Rigid3d::FromRotationVector(LogSO3(moved.rotation), moved.translation);
  out.angles = pose.angles + delta.tail<kNumJoints>();
  return out;
}

namespace {
double PelvisDisplacement(const Eigen::Vector3d& pelvis, const PoseParameters& x) {
  return (x.segment<3>(3) + x.segment<3>(0).cross(pelvis)).norm();
}
}  // namespace

struct PoseSolver::Impl {
  Impl(const LegModel& m, const PoseSolverOptions& o) : model(m), options(o), state(m) {}

  // Posed points and Jacobians of both edge vertices of every correspondence.
  void Linearize(std::span<const Correspondence> correspondences, bool jacobians) {
    const size_t n = correspondences.size();
    vertex_ids.resize(2 * n);
    points.resize(2 * n);
    if (jacobians) point_jacobians.resize(2 * n);
    for (size_t i = 0; i < n; ++i) {
      vertex_ids[2 * i] = correspondences[i].vertex_a;
      vertex_ids[2 * i + 1] = correspondences[i].vertex_b;
    }
    LinearizeVertices(model, state, vertex_ids, RootJacobian::kWorldTwist, points,
                      jacobians ? std::span<PointPoseJacobian>(point_jacobians) : std::span<PointPoseJacobian>());
  }

  Eigen::Vector3d Point(const Correspondence& c, size_t i) const {
    return (1.0 - c.edge_parameter) * points[2 * i] + c.edge_parameter * points[2 * i + 1];
  }

  double RmsDistance(std::span<const Correspondence> correspondences) const {
    double sum = 0.0, weights = 0.0;
    for (size_t i = 0; i < correspondences.size(); ++i) {
      const Correspondence& c = correspondences[i];
      sum += c.weight * c.line_in_world.Residual(Point(c, i)).squaredNorm();
      weights += c.weight;
    }
    return weights > 0.0 ? std::sqrt(sum / weights) : 0.0;
  }

  // Accumulates every row at the current linearisation into `accumulator`; returns the prior rows.
  PriorRows AccumulateRows(std::span<const Correspondence> correspondences, const ParzenPrior* prior,
                           const JointAngles& angles) {
    accumulator.Reset();
    for (size_t i = 0; i < correspondences.size(); ++i) {
      const Correspondence& c = correspondences[i];
      if (!(c.weight > 0.0)) continue;
      const double t = c.edge_parameter;
      const Eigen::Vector3d X = Point(c, i);
      const PointPoseJacobian J = (1.0 - t) * point_jacobians[2 * i] + t * point_jacobians[2 * i + 1];
      const Eigen::Vector3d& d = c.line_in_world.direction;
      const Eigen::Matrix<double, 3, kCols> A = -std::sqrt(c.weight) * (Hat(d) * J);
      const Eigen::Vector3d b = std::sqrt(c.weight) * (c.line_in_world.moment - X.cross(d));
      for (int r = 0; r < 3; ++r) accumulator.AddRow(A.row(r), b(r));
    }
    PriorRows rows;
    if (prior != nullptr) {
      PriorRowOptions row_options;
      row_options.prior_weight = options.prior_weight;
      row_options.step = options.prior_step;
      rows = prior->ComputePriorRows(angles, static_cast<int>(correspondences.size()), row_options);
      for (int k = 0; k < rows.num_rows; ++k) {
        Eigen::Matrix<double, 1, kCols> a = Eigen::Matrix<double, 1, kCols>::Zero();
        a(kNumRootParameters + rows.joint[k]) = rows.weight[k];
        accumulator.AddRow(a, rows.rhs[k]);
      }
    }
    return rows;
  }

  // Minimum-norm least-squares step of |R x - c| with the joints in `held` fixed to held_step.
  PoseParameters SolveHeld(const Matrix18d& R, const Vector18d& c, const std::array<bool, kNumJoints>& held,
                           const JointAngles& held_step, int* rank) {
    Matrix18d R_free = R;
    Vector18d c_free = c;
    for (int j = 0; j < kNumJoints; ++j) {
      if (!held[j]) continue;
      c_free -= R.col(kNumRootParameters + j) * held_step(j);
      R_free.col(kNumRootParameters + j).setZero();
    }
    cod.setThreshold(options.rank_threshold);
    cod.compute(R_free);
    *rank = static_cast<int>(cod.rank());
    PoseParameters x = cod.solve(c_free);
    for (int j = 0; j < kNumJoints; ++j) {
      if (held[j]) x(kNumRootParameters + j) = held_step(j);
    }
    return x;
  }

  // The step of one iteration, inside the joint limits (the active set of the header).
  PoseParameters LimitedStep(const Matrix18d& R, const Vector18d& c, const JointAngles& angles, int* rank,
                             int* num_held) {
    std::array<bool, kNumJoints> held{};
    JointAngles held_step = JointAngles::Zero();
    const auto& limits = model.joint_limits();
    PoseParameters x;
    for (int round = 0; round <= kNumJoints; ++round) {
      x = SolveHeld(R, c, held, held_step, rank);
      if (!options.enforce_joint_limits) break;
      bool added = false;
      for (int j = 0; j < kNumJoints; ++j) {
        if (held[j]) continue;
        const double next = angles(j) + x(kNumRootParameters + j);
        const double bound = next > limits[j].upper ? limits[j].upper : next < limits[j].lower ? limits[j].lower : next;
        if (bound != next) {
          held[j] = true;
          held_step(j) = bound - angles(j);
          added = true;
        }
      }
      if (!added) break;
    }
    *num_held = static_cast<int>(std::count(held.begin(), held.end(), true));
    return x;
  }

  // Scales the step into the trust region (towards zero: a step inside the limits stays inside).
  // The translation is the pelvis origin's first-order displacement v + omega x p (the twist's v
  // alone is the motion of the world origin).
  void Limit(const Eigen::Vector3d& pelvis, PoseParameters* x) const {
    const double angle = std::max(x->tail<kNumJoints>().cwiseAbs().maxCoeff(), x->segment<3>(0).norm());
    const double translation = PelvisDisplacement(pelvis, *x);
    double scale = 1.0;
    if (angle > options.max_angle_step) scale = options.max_angle_step / angle;
    if (translation * scale > options.max_translation_step) scale = options.max_translation_step / translation;
    *x *= scale;
  }

  const LegModel& model;
  PoseSolverOptions options;
  LegState state;
  std::vector<int> vertex_ids;
  std::vector<Eigen::Vector3d> points;
  std::vector<PointPoseJacobian> point_jacobians;
  TriangularAccumulator accumulator;
  Eigen::CompleteOrthogonalDecomposition<Matrix18d> cod;
};

PoseSolver::PoseSolver(const LegModel& model, const PoseSolverOptions& options) {
  options.Validate();
  impl_ = std::make_unique<Impl>(model, options);
}
PoseSolver::~PoseSolver() = default;
PoseSolver::PoseSolver(PoseSolver&&) noexcept = default;
PoseSolver& PoseSolver::operator=(PoseSolver&&) noexcept = default;

const PoseSolverOptions& PoseSolver::options() const { return impl_->options; }

PoseSolveSummary PoseSolver::Solve(std::span<const Correspondence> correspondences, const ParzenPrior* prior,
                                   LegPose* pose) {
  Impl& m = *impl_;
  PoseSolveSummary summary;
  summary.num_correspondences = static_cast<int>(correspondences.size());
  Matrix18d R;
  Vector18d c;
  for (int iteration = 0; iteration < m.options.max_iterations; ++iteration) {
    UpdateKinematics(m.model, *pose, &m.state);
    m.Linearize(correspondences, /*jacobians=*/true);
    const PriorRows rows = m.AccumulateRows(correspondences, prior, pose->angles);
    m.accumulator.Finish(&R, &c);
    PoseParameters x = m.LimitedStep(R, c, pose->angles, &summary.rank, &summary.joints_held_at_limits);
    const Eigen::Vector3d pelvis = pose->world_from_pelvis.translation;
    m.Limit(pelvis, &x);
    *pose = ApplyPoseStep(*pose, x);
    ++summary.iterations;
    summary.last_angle_step = std::max(x.tail<kNumJoints>().cwiseAbs().maxCoeff(), x.head<3>().norm());
    summary.last_translation_step = (pose->world_from_pelvis.translation - pelvis).norm();
    summary.prior_weight = rows.num_rows > 0 ? rows.weight[0] : 0.0;
    if (summary.last_angle_step < m.options.angle_tolerance &&
        summary.last_translation_step < m.options.translation_tolerance) {
      summary.converged = true;
      break;
    }
  }
  UpdateKinematics(m.model, *pose, &m.state);
  m.Linearize(correspondences, /*jacobians=*/false);
  summary.rms_distance = m.RmsDistance(correspondences);
  if (prior != nullptr) {
    PriorRowOptions row_options;
    row_options.prior_weight = m.options.prior_weight;
    row_options.step = m.options.prior_step;
    const PriorRows rows = prior->ComputePriorRows(pose->angles, summary.num_correspondences, row_options);
    summary.prior_log_density = rows.log_density;
    double pull = 0.0;
    for (int k = 0; k < rows.num_rows; ++k) {
      if (rows.weight[k] > 0.0) pull += std::pow(rows.rhs[k] / rows.weight[k], 2);
    }
    summary.prior_pull = std::sqrt(pull);
  }
  return summary;
}

void PoseSolver::BuildSystem(std::span<const Correspondence> correspondences, const ParzenPrior* prior,
                             const LegPose& pose, Eigen::MatrixXd* A, Eigen::VectorXd* b) {
  Impl& m = *impl_;
  UpdateKinematics(m.model, pose, &m.state);
  m.Linearize(correspondences, /*jacobians=*/true);
  const int n = static_cast<int>(correspondences.size());
  PriorRows rows;
  if (prior != nullptr) {
    PriorRowOptions row_options;
    row_options.prior_weight = m.options.prior_weight;
    row_options.step = m.options.prior_step;
    rows = prior->ComputePriorRows(pose.angles, n, row_options);
  }
  A->setZero(3 * n + rows.num_rows, kCols);
  b->setZero(3 * n + rows.num_rows);
  for (int i = 0; i < n; ++i) {
    const Correspondence& c = correspondences[i];
    const double t = c.edge_parameter;
    const PointPoseJacobian J = (1.0 - t) * m.point_jacobians[2 * i] + t * m.point_jacobians[2 * i + 1];
    const Eigen::Vector3d& d = c.line_in_world.direction;
    A->block<3, kCols>(3 * i, 0) = -std::sqrt(c.weight) * (Hat(d) * J);
    b->segment<3>(3 * i) = std::sqrt(c.weight) * (c.line_in_world.moment - m.Point(c, i).cross(d));
  }
  for (int k = 0; k < rows.num_rows; ++k) {
    (*A)(3 * n + k, kNumRootParameters + rows.joint[k]) = rows.weight[k];
    (*b)(3 * n + k) = rows.rhs[k];
  }
}

}  // namespace legtrack
