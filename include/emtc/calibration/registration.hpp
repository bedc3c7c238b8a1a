// emtc: registration of a reference frame (robot base, optical tracker, room) to the tracker
// frame, for calibration tables whose true poses were recorded in the reference frame.
//
// true pose in the tracker frame = T_tracker_reference * true pose in the reference frame * S,
// T rigid, S the sensor's fixed pose on what the reference holds (the marker, the tool flange).
//   rigid:    T by Umeyama / Horn on the positions (no scale), S a rotation only (the chordal
//             mean of the mounting rotations; identity when the table has no orientation);
//   hand-eye: T = Y and S = X of AX = YB, 6 DOF each, the lever arm included (hand_eye.hpp).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <string>

#include "emtc/core/calibration_table.hpp"
#include "emtc/core/error.hpp"

namespace emtc {

enum class RegistrationType { Rigid, HandEye };

inline const char* toString(RegistrationType t) { return t == RegistrationType::HandEye ? "hand-eye" : "rigid"; }

template <typename Scalar>
struct Registration {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Quaternion = Eigen::Quaternion<Scalar>;
  RegistrationType type = RegistrationType::Rigid;
  Quaternion rotation = Quaternion::Identity();  ///< tracker_from_reference
  Vector3 translation = Vector3::Zero();         ///< reference origin in the tracker frame
  Quaternion sensor_offset = Quaternion::Identity();  ///< right-multiplied mounting rotation (X's rotation)
  Vector3 sensor_translation = Vector3::Zero();  ///< the sensor's origin in the marker frame (X's translation, the lever arm)

  /// A true pose in the reference frame (the marker), in the tracker frame (the sensor).
  Pose<Scalar> toTracker(const Pose<Scalar>& reference_pose) const {
    Pose<Scalar> p = trackerFromReference() * reference_pose;
    p.position += p.orientation * sensor_translation;
    p.orientation = (p.orientation * sensor_offset).normalized();
    return p;
  }

  /// The sensor in the marker frame (X).
  Pose<Scalar> markerFromSensor() const { return Pose<Scalar>(sensor_offset, sensor_translation); }

  /// The reference frame in the tracker frame.
  Pose<Scalar> trackerFromReference() const { return Pose<Scalar>(rotation, translation); }

  template <typename Other>
  Registration<Other> cast() const {
    Registration<Other> r;
    r.rotation = rotation.template cast<Other>();
    r.translation = translation.template cast<Other>();
    r.sensor_offset = sensor_offset.template cast<Other>();
    r.sensor_translation = sensor_translation.template cast<Other>();
    r.type = type;
    return r;
  }
};

using Registrationd = Registration<double>;
using Registrationf = Registration<float>;

/// Least-squares rigid registration (Umeyama 1991, no scale) of the table's true positions
/// (reference frame) onto its measured positions (tracker frame), and the chordal mean of the
/// mounting rotations. Throws FitError when the stations do not span a plane.
template <typename Scalar>
Registration<Scalar> estimateRegistration(const CalibrationTable<Scalar>& table) {
  const long n = long(table.size());
  if (n < 3) throw FitError(table.source + ": rigid registration needs at least 3 stations, the table has " + std::to_string(n));
  Eigen::Matrix<double, 3, Eigen::Dynamic> ref(3, n), trk(3, n);
  for (long i = 0; i < n; ++i) {
    ref.col(i) = table.stations[std::size_t(i)].true_pose.position.template cast<double>();
    trk.col(i) = table.stations[std::size_t(i)].measured.position.template cast<double>();
  }
  // Rank check before Umeyama: collinear stations leave a rotation about their line free.
  const Eigen::Matrix3d cov = (ref.colwise() - ref.rowwise().mean()) * (ref.colwise() - ref.rowwise().mean()).transpose();
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(cov).singularValues();
  if (!(sv[1] > 1e-12 * sv[0])) {
    throw FitError(table.source + ": rigid registration needs true positions that span a plane; these lie on a line");
  }
  const Eigen::Matrix4d t = Eigen::umeyama(ref, trk, false);
  Registration<Scalar> r;
  r.rotation = Eigen::Quaternion<Scalar>(Eigen::Matrix3d(t.topLeftCorner<3, 3>()).template cast<Scalar>()).normalized();
  r.translation = t.topRightCorner<3, 1>().template cast<Scalar>();
  if (table.hasOrientation()) {
    // S_i = (T R_ref,i)^T R_meas,i; the mean rotation is the projection of their sum onto SO(3).
    Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
    for (const auto& s : table.stations) {
      const Eigen::Matrix3d ri = (r.rotation * s.true_pose.orientation).template cast<double>().toRotationMatrix();
      sum += ri.transpose() * s.measured.orientation.template cast<double>().toRotationMatrix();
    }
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
    r.sensor_offset = Eigen::Quaternion<Scalar>(Eigen::Matrix3d(svd.matrixU() * d * svd.matrixV().transpose()).template cast<Scalar>()).normalized();
  }
  return r;
}

/// The table with its true poses carried into the tracker frame by `r`.
template <typename Scalar>
CalibrationTable<Scalar> registeredTable(const CalibrationTable<Scalar>& table, const Registration<Scalar>& r) {
  CalibrationTable<Scalar> out = table;
  for (auto& s : out.stations) s.true_pose = r.toTracker(s.true_pose);
  return out;
}

}  // namespace emtc
