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
  v.Field({"pelvis_weight", "Weight of the row holding the pelvis tilt to the reference's, m/rad", kNoFlag},
          &o.pelvis_weight);
  v.Field({"pelvis_list_weight", "Weight of the row holding the pelvis list to the reference's, m/rad", kNoFlag},
          &o.pelvis_list_weight);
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
  if (!(pelvis_weight >= 0.0) || !std::isfinite(pelvis_weight)) {
    fail("pelvis_weight", pelvis_weight, "must be a finite number >= 0 (m/rad)");
  }
  if (!(pelvis_list_weight >= 0.0) || !std::isfinite(pelvis_list_weight)) {
    fail("pelvis_list_weight", pelvis_list_weight, "must be a finite number >= 0 (m/rad)");
  }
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
// Horizontal unit forward and left axes of a pelvis orientation, its up axis, and the length of its
// forward axis' horizontal part.
double PelvisAxes(const Eigen::Matrix3d& R, Eigen::Vector3d* forward, Eigen::Vector3d* left, Eigen::Vector3d* up) {
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d f = R.col(0) - R.col(0).dot(z) * z;
  const double length = f.norm();
  *forward = length > 1e-9 ? Eigen::Vector3d(f / length) : Eigen::Vector3d::UnitX();  // lying flat: any heading
  *left = z.cross(*forward);
  *up = R.col(2);
  return std::max(length, 1e-9);
}

// Gradients by the world rotation omega (R' = Exp(omega) R) of the tilt and the list, atan2(u . a,
// u . z) with a the horizontal forward / left axis: u' = u + omega x u, and a turns with the heading,
// da = (P - a_f a_f^T)(omega x f) / |P f| for the forward axis (P the horizontal projection, f = R e_x),
// z x that for the left one. Rows 0 (tilt) and 1 (list).
Eigen::Matrix<double, 2, 3> LeanGradients(const Eigen::Matrix3d& R) {
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d fh, lh, u;
  const double length = PelvisAxes(R, &fh, &lh, &u);
  const Eigen::Vector3d f = R.col(0);
  // M = P - fh fh^T (symmetric): v . da_forward = omega . (f x M v) / |P f|.
  auto turn = [&](const Eigen::Vector3d& v) {
    Eigen::Vector3d mv = v - v.dot(z) * z - v.dot(fh) * fh;
    return Eigen::Vector3d(f.cross(mv) / length);
  };
  const Eigen::Vector3d d_uz = u.cross(z);
  const Eigen::Vector3d d_uf = u.cross(fh) + turn(u);
  const Eigen::Vector3d d_ul = u.cross(lh) + turn(u.cross(z));  // u . (z x da) = da . (u x z)
  Eigen::Matrix<double, 2, 3> g;
  const double uz = u.dot(z);
  const double uf = u.dot(fh), ul = u.dot(lh);
  g.row(0) = ((uz * d_uf - uf * d_uz) / std::max(1e-12, uf * uf + uz * uz)).transpose();
  g.row(1) = ((uz * d_ul - ul * d_uz) / std::max(1e-12, ul * ul + uz * uz)).transpose();
  return g;
}

double PelvisDisplacement(const Eigen::Vector3d& pelvis, const PoseParameters& x) {
  return (x.segment<3>(3) + x.segment<3>(0).cross(pelvis)).norm();
}
}  // namespace

Eigen::Vector2d PelvisTiltList(const Eigen::Matrix3d& R) {
  Eigen::Vector3d f, l, u;
  PelvisAxes(R, &f, &l, &u);
  return Eigen::Vector2d(std::atan2(u.dot(f), u.z()), std::atan2(u.dot(l), u.z()));
}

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
      Eigen::Matrix<double, 2, kCols> A;
      Eigen::Vector2d b;
      if (PelvisRows(static_cast<int>(correspondences.size()), &A, &b)) {
        accumulator.AddRow(A.row(0), b(0));
        accumulator.AddRow(A.row(1), b(1));
      }
    }
    return rows;
  }

  // The two pelvis rows at the current linearisation (the header); false when there are none.
  bool PelvisRows(int num_correspondences, Eigen::Matrix<double, 2, kCols>* A, Eigen::Vector2d* b) const {
    if (!has_reference || !(options.pelvis_weight > 0.0 || options.pelvis_list_weight > 0.0)) return false;
    const double n = std::sqrt(static_cast<double>(std::max(1, num_correspondences)));
    const Eigen::DiagonalMatrix<double, 2> w(options.pelvis_weight * n, options.pelvis_list_weight * n);
    const Eigen::Matrix3d R = state.world_from_segment(0).rotation;
    A->setZero();
    A->leftCols<3>() = w * LeanGradients(R);
    *b = w * (reference_lean - PelvisTiltList(R));
    return true;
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
  bool has_reference = false;
  Eigen::Vector2d reference_lean = Eigen::Vector2d::Zero();  // (tilt, list) of the reference, rad
};

PoseSolver::PoseSolver(const LegModel& model, const PoseSolverOptions& options) {
  options.Validate();
  impl_ = std::make_unique<Impl>(model, options);
}
PoseSolver::~PoseSolver() = default;
PoseSolver::PoseSolver(PoseSolver&&) noexcept = default;
PoseSolver& PoseSolver::operator=(PoseSolver&&) noexcept = default;

const PoseSolverOptions& PoseSolver::options() const { return impl_->options; }

void PoseSolver::SetPelvisReference(const Rigid3d& world_from_pelvis) {
  impl_->has_reference = true;
  impl_->reference_lean = PelvisTiltList(world_from_pelvis.rotation);
}
void PoseSolver::ClearPelvisReference() { impl_->has_reference = false; }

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
    if (m.has_reference && (m.options.pelvis_weight > 0.0 || m.options.pelvis_list_weight > 0.0)) {
      const Eigen::Vector2d offset = PelvisTiltList(pose->world_from_pelvis.rotation) - m.reference_lean;
      summary.pelvis_tilt_offset = offset(0);
      summary.pelvis_list_offset = offset(1);
    }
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
  Eigen::Matrix<double, 2, kCols> A_pelvis;
  Eigen::Vector2d b_pelvis;
  const int pelvis_rows = prior != nullptr && m.PelvisRows(n, &A_pelvis, &b_pelvis) ? 2 : 0;
  A->setZero(3 * n + rows.num_rows + pelvis_rows, kCols);
  b->setZero(3 * n + rows.num_rows + pelvis_rows);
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
  if (pelvis_rows > 0) {
    A->bottomRows<2>() = A_pelvis;
    b->tail<2>() = b_pelvis;
  }
}

}  // namespace legtrack
