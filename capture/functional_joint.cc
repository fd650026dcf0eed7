#include "capture/functional_joint.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "core/csv.h"
#include "core/error.h"
#include "core/text.h"

namespace legtrack {

void FunctionalJointOptions::Validate() const {
  if (min_frames < 3) ThrowInputError("functional_joint.min_frames = " + std::to_string(min_frames), "must be >= 3");
  if (!(min_conditioning > 0.0) || !std::isfinite(min_conditioning)) {
    ThrowInputError("functional_joint.min_conditioning = " + FormatDouble(min_conditioning), "must be a finite number > 0");
  }
}

std::string FunctionalJointCentre::BriefReport() const {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(2);
  s << "SCoRE over " << CountOf(num_frames, "frame") << ": residual RMS " << 1000 * rms_residual << " mm, conditioning "
    << std::setprecision(3) << conditioning;
  return s.str();
}

namespace {

int CountValid(const MarkerRecording& rec, int frame, const std::vector<int>& markers) {
  int n = 0;
  for (int m : markers) n += rec.IsValid(frame, m) ? 1 : 0;
  return n;
}

// The first frame with every cluster marker valid; -1 if none.
int ReferenceFrame(const MarkerRecording& rec, const std::vector<int>& markers) {
  for (int f = 0; f < rec.NumFrames(); ++f) {
    if (CountValid(rec, f, markers) == static_cast<int>(markers.size())) return f;
  }
  return -1;
}

std::vector<Eigen::Vector3d> Positions(const MarkerRecording& rec, int frame, const std::vector<int>& markers) {
  std::vector<Eigen::Vector3d> out;
  for (int m : markers) out.push_back(rec.Position(frame, m));  // NaN when missing
  return out;
}

// Both clusters' rigid motion from their reference shapes, in every frame where each has >= 3 valid
// markers (Kabsch fits).
struct ClusterPose {
  int frame;
  Eigen::Matrix3d Ra, Rb;
  Eigen::Vector3d ta, tb;
};
struct ClusterMotion {
  int reference_frame_a = -1, reference_frame_b = -1;
  std::vector<ClusterPose> poses;
};

// The validation and per-frame cluster fits shared by the centre and the axis estimates: `what` names
// the estimate in messages ("functional joint centre", "functional hinge axis"). InputError naming the
// recording when a cluster never shows all its markers or fewer than options.min_frames frames fit.
ClusterMotion FitClusterMotion(const MarkerRecording& recording, const std::vector<int>& markers_a,
                               const std::vector<int>& markers_b, const FunctionalJointOptions& options,
                               const std::string& what) {
  options.Validate();
  const std::string source = recording.source().string();
  for (const std::vector<int>* cluster : {&markers_a, &markers_b}) {
    LEGTRACK_CHECK(cluster->size() >= 3) << "a cluster for the " << what << " needs 3 markers";
    for (int m : *cluster) LEGTRACK_CHECK(m >= 0 && m < recording.NumMarkers()) << "marker column " << m;
  }
  ClusterMotion out;
  out.reference_frame_a = ReferenceFrame(recording, markers_a);
  out.reference_frame_b = ReferenceFrame(recording, markers_b);
  if (out.reference_frame_a < 0 || out.reference_frame_b < 0) {
    ThrowInputError(source, "no frame shows every marker of a cluster for the " + what,
                    "Use a trial in which each segment's markers are all visible at least once");
  }
  const std::vector<Eigen::Vector3d> ref_a = Positions(recording, out.reference_frame_a, markers_a);
  const std::vector<Eigen::Vector3d> ref_b = Positions(recording, out.reference_frame_b, markers_b);
  for (int f = 0; f < recording.NumFrames(); ++f) {
    ClusterPose p{f, {}, {}, {}, {}};
    // Frames whose valid markers of a cluster are fewer than 3 or on a line do not fix its rotation.
    RigidFitSummary fit;
    if (!FitRigidTransform(ref_a, Positions(recording, f, markers_a), &p.Ra, &p.ta, &fit) || !fit.IsSolutionUsable()) continue;
    if (!FitRigidTransform(ref_b, Positions(recording, f, markers_b), &p.Rb, &p.tb, &fit) || !fit.IsSolutionUsable()) continue;
    out.poses.push_back(p);
  }
  if (static_cast<int>(out.poses.size()) < options.min_frames) {
    ThrowInputError(source, "only " + CountOf(out.poses.size(), "frame") + (out.poses.size() == 1 ? " shows" : " show") + " 3 markers (not on one line) of both segments; the " + what +
                                " needs " + std::to_string(options.min_frames));
  }
  return out;
}

}  // namespace

std::string FunctionalHingeAxis::BriefReport() const {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << "hinge axis over " << CountOf(num_frames, "frame") << ": residual RMS " << rms_residual * 180.0 / M_PI << " deg, rotation range "
    << rotation_range * 180.0 / M_PI << " deg";
  return s.str();
}

FunctionalHingeAxis EstimateFunctionalHingeAxis(const MarkerRecording& recording, const std::vector<int>& markers_a,
                                                const std::vector<int>& markers_b, double min_rotation_range,
                                                const FunctionalJointOptions& options) {
  LEGTRACK_CHECK(min_rotation_range > 0) << "min_rotation_range";
  const ClusterMotion motion = FitClusterMotion(recording, markers_a, markers_b, options, "functional hinge axis");
  const std::string source = recording.source().string();
  FunctionalHingeAxis out;
  out.reference_frame_a = motion.reference_frame_a;
  out.reference_frame_b = motion.reference_frame_b;
  out.num_frames = static_cast<int>(motion.poses.size());
  // B's rotation relative to A, from the first usable frame: its largest angle is the range.
  const Eigen::Matrix3d rel0 = motion.poses.front().Ra.transpose() * motion.poses.front().Rb;
  Eigen::Matrix<double, 6, 6> normal = Eigen::Matrix<double, 6, 6>::Zero();
  for (const ClusterPose& p : motion.poses) {
    Eigen::Matrix<double, 3, 6> row;
    row << p.Ra, -p.Rb;
    normal += row.transpose() * row;
    const Eigen::Matrix3d rel = p.Ra.transpose() * p.Rb;
    out.rotation_range = std::max(out.rotation_range, Eigen::AngleAxisd(rel0.transpose() * rel).angle());
  }
  if (!(out.rotation_range >= min_rotation_range)) {
    ThrowInputError(source, "the motion does not determine the functional hinge axis (rotation range " +
                                FormatDouble(out.rotation_range * 180.0 / M_PI) + " deg, below " +
                                FormatDouble(min_rotation_range * 180.0 / M_PI) + " deg)",
                    "Use a trial in which the joint flexes through a larger range");
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(normal);
  const Eigen::Matrix<double, 6, 1> x = eig.eigenvectors().col(0);  // smallest eigenvalue
  out.axis_in_a_reference = x.head<3>().normalized();
  out.axis_in_b_reference = x.tail<3>().normalized();
  double sum_sq = 0;
  for (const ClusterPose& p : motion.poses) {
    const double c = std::clamp((p.Ra * out.axis_in_a_reference).dot(p.Rb * out.axis_in_b_reference), -1.0, 1.0);
    sum_sq += std::pow(std::acos(c), 2);
  }
  out.rms_residual = std::sqrt(sum_sq / motion.poses.size());
  // A point of the axis: the SCoRE system [R_a -R_b][c_a; c_b] = t_b - t_a in unknowns relative to
  // m, the midpoint of the reference centroids, solved without its smallest singular direction.
  const auto centroid = [&](int frame, const std::vector<int>& markers) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int m : markers) sum += recording.Position(frame, m);
    return Eigen::Vector3d(sum / markers.size());
  };
  const Eigen::Vector3d mid =
      0.5 * (centroid(motion.reference_frame_a, markers_a) + centroid(motion.reference_frame_b, markers_b));
  Eigen::MatrixXd A(3 * motion.poses.size(), 6);
  Eigen::VectorXd b(3 * motion.poses.size());
  for (size_t k = 0; k < motion.poses.size(); ++k) {
    const ClusterPose& p = motion.poses[k];
    A.block<3, 3>(3 * k, 0) = p.Ra;
    A.block<3, 3>(3 * k, 3) = -p.Rb;
    b.segment<3>(3 * k) = p.tb - p.ta - (p.Ra - p.Rb) * mid;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
  Eigen::Matrix<double, 6, 1> p = Eigen::Matrix<double, 6, 1>::Zero();
  for (int i = 0; i < 5; ++i) {
    p += svd.matrixV().col(i) * (svd.matrixU().col(i).dot(b) / svd.singularValues()(i));
  }
  out.point_in_a_reference = mid + p.head<3>();
  out.point_in_b_reference = mid + p.tail<3>();
  const Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  out.point_in_world.assign(recording.NumFrames(), nan);
  out.axis_in_world.assign(recording.NumFrames(), nan);
  double point_sq = 0;
  for (const ClusterPose& p : motion.poses) {
    const Eigen::Vector3d from_a = p.Ra * out.point_in_a_reference + p.ta;
    const Eigen::Vector3d from_b = p.Rb * out.point_in_b_reference + p.tb;
    out.point_in_world[p.frame] = 0.5 * (from_a + from_b);
    point_sq += (from_a - from_b).squaredNorm();
    const Eigen::Vector3d na = p.Ra * out.axis_in_a_reference;
    Eigen::Vector3d nb = p.Rb * out.axis_in_b_reference;
    if (na.dot(nb) < 0) nb = -nb;
    out.axis_in_world[p.frame] = (na + nb).normalized();
  }
  out.point_rms_residual = std::sqrt(point_sq / motion.poses.size());
  return out;
}

FunctionalJointCentre EstimateFunctionalJointCentre(const MarkerRecording& recording, const std::vector<int>& markers_a,
                                                    const std::vector<int>& markers_b,
                                                    const FunctionalJointOptions& options,
                                                    const FunctionalJointPrior* prior) {
  const ClusterMotion motion = FitClusterMotion(recording, markers_a, markers_b, options, "functional joint centre");
  const std::vector<ClusterPose>& poses = motion.poses;
  const std::string source = recording.source().string();
  FunctionalJointCentre out;
  out.reference_frame_a = motion.reference_frame_a;
  out.reference_frame_b = motion.reference_frame_b;
  out.num_frames = static_cast<int>(poses.size());
  // [R_a  -R_b] [c_a; c_b] = t_b - t_a, stacked over the frames (and the prior's rows below).
  const bool regularised = prior != nullptr && prior->weight > 0;
  if (prior != nullptr) {
    LEGTRACK_CHECK(prior->weight >= 0) << "prior weight";
    LEGTRACK_CHECK(static_cast<int>(prior->centre_in_world.size()) == recording.NumFrames()) << "prior frames";
  }
  const int prior_rows = regularised ? 6 : 0;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3 * poses.size() + prior_rows, 6);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(3 * poses.size() + prior_rows);
  for (size_t k = 0; k < poses.size(); ++k) {
    A.block<3, 3>(3 * k, 0) = poses[k].Ra;
    A.block<3, 3>(3 * k, 3) = -poses[k].Rb;
    b.segment<3>(3 * k) = poses[k].tb - poses[k].ta;
  }
  if (regularised) {
    Eigen::Vector3d sum_a = Eigen::Vector3d::Zero(), sum_b = Eigen::Vector3d::Zero();
    int n = 0;
    for (const ClusterPose& p : poses) {
      const Eigen::Vector3d& c = prior->centre_in_world[p.frame];
      if (!c.allFinite()) continue;
      sum_a += p.Ra.transpose() * (c - p.ta);
      sum_b += p.Rb.transpose() * (c - p.tb);
      ++n;
    }
    if (n == 0) ThrowInputError(source, "the prior of the functional joint centre has no value in the frames used");
    const double s = std::sqrt(prior->weight * poses.size());
    A.bottomRows<6>() = s * Eigen::Matrix<double, 6, 6>::Identity();
    b.segment<3>(3 * poses.size()) = s * sum_a / n;
    b.segment<3>(3 * poses.size() + 3) = s * sum_b / n;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& sv = svd.singularValues();
  out.conditioning = sv(0) > 0 ? sv(sv.size() - 1) / sv(0) : 0.0;
  if (!(out.conditioning >= options.min_conditioning)) {
    ThrowInputError(source, "the motion does not determine the functional joint centre (conditioning " + FormatDouble(out.conditioning) +
                                ", below " + FormatDouble(options.min_conditioning) + ")",
                    "Use a trial in which the joint rotates about more than one axis (e.g. a star arc or walking with turns)");
  }
  const Eigen::VectorXd x = svd.solve(b);
  out.centre_in_a_reference = x.head<3>();
  out.centre_in_b_reference = x.tail<3>();
  out.centre_in_world.assign(recording.NumFrames(), Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  double sum_sq = 0;
  for (const ClusterPose& p : poses) {
    const Eigen::Vector3d from_a = p.Ra * out.centre_in_a_reference + p.ta;
    const Eigen::Vector3d from_b = p.Rb * out.centre_in_b_reference + p.tb;
    out.centre_in_world[p.frame] = 0.5 * (from_a + from_b);
    sum_sq += (from_a - from_b).squaredNorm();
  }
  out.rms_residual = std::sqrt(sum_sq / poses.size());
  return out;
}

}  // namespace legtrack
