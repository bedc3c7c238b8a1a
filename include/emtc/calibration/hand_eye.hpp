// emtc: hand-eye registration of a reference tracker (optical tracker, robot) to the EM tracker:
// the AX = YB problem with the lever arm.
//
//   B_i = Y A_i X      B_i: the EM sensor's reading in the tracker frame (the table's measured pose)
//                      A_i: the marker (tool flange) in the reference frame (the table's true pose)
//                      Y:   the reference frame in the tracker frame (6 DOF, unknown)
//                      X:   the EM sensor in the marker frame (6 DOF, unknown: the lever arm)
//
// Closed form (Shah 2013): the rotations from the null vector of the stacked Kronecker system
// (I (x) R_A,i) vec R_X - (R_B,i^T (x) I) vec R_Y^T = 0 (SVD), each projected onto SO(3); the
// translations from [R_Y R_A,i  I] [t_X; t_Y] = t_B,i - R_Y t_A,i by QR. Then Gauss-Newton with
// Huber weights (IRLS; in the second half, stations beyond twice the Huber limit weigh nothing)
// on the position and weighted rotation residuals, each step solved by QR of
// the weighted Jacobian (never the normal equations); the parameters' standard deviations from
// that Jacobian's R factor at the solution, scaled by the residuals' robust spread.
//
// Marker rotations all about one axis a (a SCARA robot, a turntable, two orientations): the
// lever arm's component along a moves every reading by the same vector, as Y's translation
// does, so it is not determined and not needed at those orientations. It is reported as 0 and
// carried in Y (`unobservable_axis`); Y's rotation then comes from the positions, since the
// Kronecker system leaves a family of rotations (Y turned about a, X back).
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "emtc/calibration/registration.hpp"
#include "emtc/core/calibration_table.hpp"
#include "emtc/core/error.hpp"
#include "emtc/core/rotation.hpp"
#include "emtc/detail/compiled.hpp"

namespace emtc {

struct HandEyeOptions {
  double huber = 2.0;     ///< Huber threshold in robust sigmas of the residuals
  int iterations = 30;    ///< Gauss-Newton / IRLS iterations
  /// Length per radian that makes a rotation residual count like a position residual; <= 0:
  /// chosen from the data (the ratio of the residuals' robust spreads after the closed form).
  double rotation_weight = 0;
  /// Relative rotations whose axes span less than this (radians of rotation off the dominant
  /// axis) count as rotations about one axis.
  double min_axis_spread = 1e-3;
};

/// The estimate and how well it is determined.
struct HandEyeResult {
  Posed tracker_from_reference;  ///< Y
  Posed marker_from_sensor;      ///< X (its position is the lever arm, in the marker frame)
  /// Standard deviations: Y's rotation (rad, rotation vector), Y's translation, X's rotation, X's
  /// translation (length unit of the table).
  Eigen::Matrix<double, 12, 1> sd = Eigen::Matrix<double, 12, 1>::Constant(std::numeric_limits<double>::quiet_NaN());
  std::vector<double> position_residual;  ///< |p(Y A_i X) - p(B_i)| per station
  std::vector<double> angle_residual;     ///< rotation angle between Y A_i X and B_i, radians
  std::vector<char> downweighted;         ///< Huber weight below 1 at the solution
  double rotation_weight = 0;             ///< length per radian used
  int iterations = 0;
  /// Zero, or the axis (marker frame, unit) about which every marker rotation turned: the
  /// lever arm's component along it is undetermined, reported as 0 and carried in Y's
  /// translation (exact at rotations about that axis); its standard deviation is not in `sd`.
  Eigen::Vector3d unobservable_axis = Eigen::Vector3d::Zero();

  Registrationd registration() const {
    Registrationd r;
    r.type = RegistrationType::HandEye;
    r.rotation = tracker_from_reference.orientation;
    r.translation = tracker_from_reference.position;
    r.sensor_offset = marker_from_sensor.orientation;
    r.sensor_translation = marker_from_sensor.position;
    return r;
  }
};

namespace hand_eye_detail {

inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const std::size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + long(h), v.end());
  return v[h];
}

/// Robust spread (MAD about zero, as a normal sigma) of non-negative residual norms.
inline double robustSigma(const std::vector<double>& r) { return 1.4826 * median(r); }

/// The rotation nearest `m` in the Frobenius norm (SVD, determinant +1).
EMTC_COMPILED_INLINE Eigen::Matrix3d nearestRotation(const Eigen::Matrix3d& m);

}  // namespace hand_eye_detail

/// The distinct marker orientations (true_pose) of `table`, up to `limit`: greedy clusters
/// `o.min_axis_spread` apart. 1: the orientation was held (a robot keeping the tool's).
EMTC_COMPILED_INLINE std::size_t distinctMarkerOrientations(const CalibrationTabled& table, const HandEyeOptions& o = {},
                                                            std::size_t limit = 3);

/// The axis (marker frame, unit, sign fixed) about which every marker rotation of `table` turns
/// relative to its first station's, within `o.min_axis_spread` radians off it; none when they
/// turn about two or more axes; `off_axis`, if given, receives the spread off the dominant axis
/// (radians). (The relative rotations' vectors log(q_0^-1 q_i) lie in the marker frame, where
/// X's lever arm is.)
EMTC_COMPILED_INLINE std::optional<Eigen::Vector3d> singleRotationAxis(const CalibrationTabled& table, const HandEyeOptions& o = {},
                                                                       double* off_axis = nullptr);

/// Refuses, naming the reason, a table that cannot determine X and Y: no orientation columns,
/// one marker orientation only (a held orientation: rigid registration instead), or all
/// stations on a line. Rotations about one axis are accepted (see the file comment).
EMTC_COMPILED_INLINE void checkHandEyeObservable(const CalibrationTabled& table, const HandEyeOptions& o = {});

/// The closed-form estimate (no refinement). Call checkHandEyeObservable first.
EMTC_COMPILED_INLINE HandEyeResult handEyeClosedForm(const CalibrationTabled& table, const HandEyeOptions& o = {});

/// Robust refinement of `start` (Gauss-Newton with Huber weights), with residuals and
/// standard deviations.
EMTC_COMPILED_INLINE HandEyeResult refineHandEye(const CalibrationTabled& table, const HandEyeResult& start, const HandEyeOptions& o = {});

/// Hand-eye registration of the table (true poses: the marker in the reference frame; measured:
/// the EM sensor in the tracker frame): checks, closed form, robust refinement.
EMTC_COMPILED_INLINE HandEyeResult estimateHandEye(const CalibrationTabled& table, const HandEyeOptions& o = {});

// The definitions: here header-only, in src/fitting/hand_eye.cpp under EMTC_FITTING_COMPILED.
#if !defined(EMTC_FITTING_COMPILED) || defined(EMTC_DEFINE_HAND_EYE)

namespace hand_eye_detail {

EMTC_COMPILED_INLINE Eigen::Matrix3d nearestRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

}  // namespace hand_eye_detail

EMTC_COMPILED_INLINE std::size_t distinctMarkerOrientations(const CalibrationTabled& table, const HandEyeOptions& o, std::size_t limit) {
  std::vector<Eigen::Quaterniond> distinct;
  for (const auto& s : table.stations) {
    bool seen = false;
    for (const auto& q : distinct) seen = seen || rotationAngle(q, s.true_pose.orientation) < o.min_axis_spread;
    if (!seen) distinct.push_back(s.true_pose.orientation);
    if (distinct.size() >= limit) break;
  }
  return distinct.size();
}

EMTC_COMPILED_INLINE std::optional<Eigen::Vector3d> singleRotationAxis(const CalibrationTabled& table, const HandEyeOptions& o, double* off_axis) {
  if (table.stations.empty()) return std::nullopt;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  const Eigen::Quaterniond q0 = table.stations[0].true_pose.orientation;
  for (const auto& s : table.stations) {
    const Eigen::Vector3d w = logRotation(Eigen::Quaterniond(q0.conjugate() * s.true_pose.orientation));
    scatter += w * w.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(scatter / double(table.size()));
  const double spread = std::sqrt(std::max(0.0, es.eigenvalues()[1]));  // rad off the dominant axis
  if (off_axis) *off_axis = spread;
  if (spread > o.min_axis_spread) return std::nullopt;
  Eigen::Vector3d axis = es.eigenvectors().col(2);
  Eigen::Index big;
  axis.cwiseAbs().maxCoeff(&big);
  if (axis[big] < 0) axis = -axis;  // one sign for messages and results
  return axis;
}

EMTC_COMPILED_INLINE void checkHandEyeObservable(const CalibrationTabled& table, const HandEyeOptions& o) {
  const std::string src = table.source.empty() ? "the table" : table.source;
  if (!table.hasOrientation()) throw FitError(src + ": hand-eye registration needs orientation columns on both sides");
  const std::size_t n = table.size();
  const std::size_t distinct = distinctMarkerOrientations(table, o);
  if (distinct < 2) {
    throw FitError(src + ": hand-eye registration needs at least 2 distinct marker orientations; the table has " + std::to_string(distinct) +
                   (distinct == 1 ? " (the orientation was held: register rigidly, emtc_fit --register rigid, whose translation takes the lever arm)" : ""));
  }
  // Stations on a line: the marker positions' spread is one-dimensional.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& s : table.stations) mean += s.true_pose.position;
  mean /= double(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& s : table.stations) cov += (s.true_pose.position - mean) * (s.true_pose.position - mean).transpose();
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues();
  if (!(ev[1] > 1e-12 * std::max(ev[2], 1e-300))) {
    throw FitError(src + ": hand-eye registration needs stations that span a plane; every marker position lies on a line");
  }
}

namespace hand_eye_detail {

/// X's and Y's translations given their rotations: [R_Y R_A,i  I] [t_X; t_Y] = t_B,i - R_Y t_A,i,
/// the minimum-norm solution (rank 5 when the rotations turn about one axis).
EMTC_COMPILED_INLINE Eigen::Matrix<double, 6, 1> translations(const CalibrationTabled& table, const Eigen::Matrix3d& r_y) {
  const long n = long(table.size());
  Eigen::MatrixXd a(3 * n, 6);
  Eigen::VectorXd b(3 * n);
  for (long i = 0; i < n; ++i) {
    const auto& s = table.stations[std::size_t(i)];
    a.block<3, 3>(3 * i, 0) = r_y * s.true_pose.orientation.toRotationMatrix();
    a.block<3, 3>(3 * i, 3) = Eigen::Matrix3d::Identity();
    b.segment<3>(3 * i) = s.measured.position - r_y * s.true_pose.position;
  }
  return a.completeOrthogonalDecomposition().solve(b);
}

/// The chordal mean of (R_Y R_A,i)^T R_B,i: X's rotation given Y's.
EMTC_COMPILED_INLINE Eigen::Matrix3d meanSensorRotation(const CalibrationTabled& table, const Eigen::Matrix3d& r_y) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const auto& s : table.stations)
    sum += (r_y * s.true_pose.orientation.toRotationMatrix()).transpose() * s.measured.orientation.toRotationMatrix();
  return nearestRotation(sum);
}

/// Moves the lever arm's component along `axis` (marker frame) into Y's translation: at
/// rotations about that axis R_A,i axis is one direction (their mean here, for rotations within
/// min_axis_spread of the axis), so every prediction stays as it was.
EMTC_COMPILED_INLINE void foldUnobservableLeverArm(const CalibrationTabled& table, const Eigen::Vector3d& axis, HandEyeResult& h) {
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();  // R_A,i axis, reference frame
  for (const auto& s : table.stations) direction += s.true_pose.orientation * axis;
  direction /= double(table.size());
  const double along = axis.dot(h.marker_from_sensor.position);
  h.marker_from_sensor.position -= along * axis;
  h.tracker_from_reference.position += along * (h.tracker_from_reference.orientation * direction);
  h.unobservable_axis = axis;
}

/// Y and X from their rotations and translations (t = [t_X; t_Y]).
EMTC_COMPILED_INLINE HandEyeResult resultOf(const Eigen::Matrix3d& r_x, const Eigen::Matrix3d& r_y, const Eigen::Matrix<double, 6, 1>& t) {
  HandEyeResult out;
  out.tracker_from_reference = Posed(Eigen::Quaterniond(r_y).normalized(), t.tail<3>());
  out.marker_from_sensor = Posed(Eigen::Quaterniond(r_x).normalized(), t.head<3>());
  return out;
}

/// Y's rotation from the positions (Umeyama onto the marker positions moved by the lever arm
/// found so far, none at first), X's given it, the translations; three rounds.
EMTC_COMPILED_INLINE void positionStart(const CalibrationTabled& table, Eigen::Matrix3d* r_x, Eigen::Matrix3d* r_y, Eigen::Matrix<double, 6, 1>* t) {
  const long n = long(table.size());
  Eigen::Matrix<double, 3, Eigen::Dynamic> ref(3, n), trk(3, n);
  t->setZero();
  for (int round = 0; round < 3; ++round) {
    for (long i = 0; i < n; ++i) {
      const auto& s = table.stations[std::size_t(i)];
      ref.col(i) = s.true_pose.position + s.true_pose.orientation * Eigen::Vector3d(t->head<3>());
      trk.col(i) = s.measured.position;
    }
    *r_y = Eigen::umeyama(ref, trk, false).topLeftCorner<3, 3>();
    *r_x = meanSensorRotation(table, *r_y);
    *t = translations(table, *r_y);
  }
}

}  // namespace hand_eye_detail

EMTC_COMPILED_INLINE HandEyeResult handEyeClosedForm(const CalibrationTabled& table, const HandEyeOptions& o) {
  using namespace hand_eye_detail;
  const long n = long(table.size());
  const std::optional<Eigen::Vector3d> axis = singleRotationAxis(table, o);  // the same test as refineHandEye's
  Eigen::Matrix3d r_x, r_y;
  Eigen::Matrix<double, 6, 1> t;
  if (!axis) {
    Eigen::MatrixXd k(9 * n, 18);
    for (long i = 0; i < n; ++i) {
      const auto& s = table.stations[std::size_t(i)];
      const Eigen::Matrix3d ra = s.true_pose.orientation.toRotationMatrix(), rb = s.measured.orientation.toRotationMatrix();
      // Column-major vec: vec(R_A R_X) = (I (x) R_A) vec R_X; vec(R_Y^T R_B) = (R_B^T (x) I) vec R_Y^T.
      Eigen::Matrix<double, 9, 9> left = Eigen::Matrix<double, 9, 9>::Zero(), right;
      for (int c = 0; c < 3; ++c) left.block<3, 3>(3 * c, 3 * c) = ra;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) right.block<3, 3>(3 * r, 3 * c) = rb(c, r) * Eigen::Matrix3d::Identity();
      k.block(9 * i, 0, 9, 9) = left;
      k.block(9 * i, 9, 9, 9) = -right;
    }
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(k, Eigen::ComputeThinV);
    const Eigen::VectorXd v = svd.matrixV().col(17);
    Eigen::Matrix3d rx = Eigen::Map<const Eigen::Matrix3d>(v.data()), ryt = Eigen::Map<const Eigen::Matrix3d>(v.data() + 9);
    // The null vector is known up to scale and sign: det(R) = 1 fixes both.
    const double scale = std::cbrt(rx.determinant());
    rx /= scale;
    ryt /= scale;
    r_x = nearestRotation(rx);
    r_y = nearestRotation(ryt).transpose();
    t = translations(table, r_y);
  } else {
    positionStart(table, &r_x, &r_y, &t);
  }
  HandEyeResult out = resultOf(r_x, r_y, t);
  if (axis) foldUnobservableLeverArm(table, *axis, out);
  return out;
}

namespace hand_eye_detail {

/// Residuals (3 position, 3 weighted rotation per station) at Y, X perturbed by
/// delta = (dw_Y, dt_Y, dw_X, dt_X) (left-multiplied rotation increments).
EMTC_COMPILED_INLINE Eigen::VectorXd residuals(const CalibrationTabled& table, const Posed& y, const Posed& x,
                                               const Eigen::Matrix<double, 12, 1>& delta, double rotation_weight) {
  const Posed yy(expRotation(Eigen::Vector3d(delta.segment<3>(0))) * y.orientation, y.position + delta.segment<3>(3));
  const Posed xx(expRotation(Eigen::Vector3d(delta.segment<3>(6))) * x.orientation, x.position + delta.segment<3>(9));
  Eigen::VectorXd r(6 * long(table.size()));
  for (std::size_t i = 0; i < table.size(); ++i) {
    const auto& s = table.stations[i];
    const Posed p = yy * s.true_pose * xx;
    r.segment<3>(6 * long(i)) = p.position - s.measured.position;
    r.segment<3>(6 * long(i) + 3) = rotation_weight * logRotation(Eigen::Quaterniond(s.measured.orientation.conjugate() * p.orientation));
  }
  return r;
}

}  // namespace hand_eye_detail

EMTC_COMPILED_INLINE HandEyeResult refineHandEye(const CalibrationTabled& table, const HandEyeResult& start, const HandEyeOptions& o) {
  using namespace hand_eye_detail;
  HandEyeResult h = start;
  const std::size_t n = table.size();
  const Eigen::Matrix<double, 12, 1> zero = Eigen::Matrix<double, 12, 1>::Zero();
  auto norms = [&](const Eigen::VectorXd& r, int part) {
    std::vector<double> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = r.segment<3>(6 * long(i) + 3 * part).norm();
    return v;
  };
  double w = o.rotation_weight;
  if (!(w > 0)) {
    const Eigen::VectorXd r = residuals(table, h.tracker_from_reference, h.marker_from_sensor, zero, 1.0);
    const double sp = robustSigma(norms(r, 0)), sr = robustSigma(norms(r, 1));
    w = sr > 0 && sp > 0 ? sp / sr : 1.0;  // noise-free: any weight; 1 length unit per radian
  }
  h.rotation_weight = w;
  // Rotations about one axis: the lever arm moves across it only (its component along the axis
  // is Y's translation at these orientations), so the steps stay in 11 parameters.
  const std::optional<Eigen::Vector3d> axis = singleRotationAxis(table, o);
  Eigen::MatrixXd basis = Eigen::MatrixXd::Identity(12, 12);
  if (axis) {
    Eigen::Matrix3d frame = Eigen::Matrix3d::Identity() - *axis * axis->transpose();
    const Eigen::JacobiSVD<Eigen::Matrix3d> across(frame, Eigen::ComputeFullU);
    basis = Eigen::MatrixXd::Zero(12, 11);
    basis.topLeftCorner(9, 9).setIdentity();
    basis.block<3, 2>(9, 9) = across.matrixU().leftCols<2>();
  }
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(long(6 * n));
  for (int it = 0; it < o.iterations; ++it) {
    const Eigen::VectorXd r = residuals(table, h.tracker_from_reference, h.marker_from_sensor, zero, w);
    // Huber weights per station on its combined residual norm, from the robust spread.
    std::vector<double> per(n);
    for (std::size_t i = 0; i < n; ++i) per[i] = r.segment<6>(6 * long(i)).norm();
    const double sigma = robustSigma(per);
    // The second half skips what is beyond twice the limit (a redescending step): Huber alone
    // still lets each gross outlier (an EM jump, an optical mismatch) pull by the limit.
    const bool skip = it >= o.iterations / 2;
    for (std::size_t i = 0; i < n; ++i) {
      const double lim = o.huber * sigma;
      double wi = sigma > 0 && per[i] > lim ? std::sqrt(lim / per[i]) : 1.0;
      if (skip && sigma > 0 && per[i] > 2 * lim) wi = 0;
      weights.segment<6>(6 * long(i)).setConstant(wi);
    }
    Eigen::MatrixXd j(6 * long(n), 12);
    for (int k = 0; k < 12; ++k) {
      Eigen::Matrix<double, 12, 1> d = zero;
      const double step = 1e-7 * (k % 6 < 3 ? 1.0 : std::max(1.0, h.tracker_from_reference.position.norm()));
      d[k] = step;
      const Eigen::VectorXd rp = residuals(table, h.tracker_from_reference, h.marker_from_sensor, d, w);
      d[k] = -step;
      const Eigen::VectorXd rm = residuals(table, h.tracker_from_reference, h.marker_from_sensor, d, w);
      j.col(k) = (rp - rm) / (2 * step);
    }
    const Eigen::MatrixXd jw = weights.asDiagonal() * j * basis;
    const Eigen::VectorXd rw = weights.cwiseProduct(r);
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(jw);
    const Eigen::Matrix<double, 12, 1> delta = -basis * qr.solve(rw);
    if (!delta.allFinite()) break;
    h.tracker_from_reference = Posed(expRotation(Eigen::Vector3d(delta.segment<3>(0))) * h.tracker_from_reference.orientation,
                                     h.tracker_from_reference.position + delta.segment<3>(3));
    h.marker_from_sensor = Posed(expRotation(Eigen::Vector3d(delta.segment<3>(6))) * h.marker_from_sensor.orientation,
                                 h.marker_from_sensor.position + delta.segment<3>(9));
    h.tracker_from_reference.orientation.normalize();
    h.marker_from_sensor.orientation.normalize();
    h.iterations = it + 1;
    if (delta.norm() < 1e-13 * (1 + h.tracker_from_reference.position.norm())) {
      if (skip) break;
      it = std::max(it, o.iterations / 2 - 1);  // converged under Huber: on to the redescending step
    }
  }
  // Residuals, downweighted stations and the standard deviations at the solution.
  const Eigen::VectorXd r = residuals(table, h.tracker_from_reference, h.marker_from_sensor, zero, w);
  h.position_residual = norms(r, 0);
  h.angle_residual = norms(r, 1);
  for (double& a : h.angle_residual) a /= w;
  std::vector<double> per(n);
  for (std::size_t i = 0; i < n; ++i) per[i] = r.segment<6>(6 * long(i)).norm();
  const double sigma = robustSigma(per);
  h.downweighted.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) h.downweighted[i] = sigma > 0 && per[i] > o.huber * sigma;
  Eigen::MatrixXd j(6 * long(n), 12);
  for (int k = 0; k < 12; ++k) {
    Eigen::Matrix<double, 12, 1> d = zero;
    const double step = 1e-7;
    d[k] = step;
    const Eigen::VectorXd rp = residuals(table, h.tracker_from_reference, h.marker_from_sensor, d, w);
    d[k] = -step;
    j.col(k) = (rp - residuals(table, h.tracker_from_reference, h.marker_from_sensor, d, w)) / (2 * step);
  }
  // Covariance sigma^2 (J^T J)^-1 = sigma^2 R^-1 R^-T from the QR of J, per residual component
  // (sigma of a component: the combined 6-vector's robust spread over sqrt(6)).
  // (In the parameters the steps took: the covariance of the 12 is basis C basis^T.)
  const long m = basis.cols();
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(j * basis);
  const Eigen::MatrixXd rr = qr.matrixQR().topRows(m).triangularView<Eigen::Upper>();
  const Eigen::MatrixXd rinv = basis * rr.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(m, m));
  const double component_sigma = sigma / std::sqrt(6.0);
  for (int k = 0; k < 12; ++k) h.sd[k] = component_sigma * rinv.row(k).norm();
  // Whatever the start held along the axis, it is reported in Y.
  if (axis) foldUnobservableLeverArm(table, *axis, h);
  return h;
}

EMTC_COMPILED_INLINE HandEyeResult estimateHandEye(const CalibrationTabled& table, const HandEyeOptions& o) {
  checkHandEyeObservable(table, o);
  HandEyeResult best = refineHandEye(table, handEyeClosedForm(table, o), o);
  // Near one axis (the others within 0.1 rad) the Kronecker system is nearly the one-axis family
  // and its start can be poor: refined from the positions' start too, the smaller median
  // position residual kept.
  double off_axis = 0;
  if (!singleRotationAxis(table, o, &off_axis) && off_axis < 0.1) {
    Eigen::Matrix3d r_x, r_y;
    Eigen::Matrix<double, 6, 1> t;
    hand_eye_detail::positionStart(table, &r_x, &r_y, &t);
    HandEyeResult other = refineHandEye(table, hand_eye_detail::resultOf(r_x, r_y, t), o);
    if (hand_eye_detail::median(other.position_residual) < hand_eye_detail::median(best.position_residual)) best = std::move(other);
  }
  return best;
}

#endif  // definitions

}  // namespace emtc
