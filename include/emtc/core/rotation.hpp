// emtc: rotations in the tracker frame.
//
// R is the sensor's rotation in the tracker frame (v_tracker = R v_sensor, as in tf).
// The paper (Kindratenko, "Calibration of electromagnetic tracking devices") uses
// azimuth alpha, elevation beta, roll gamma (radians here) and the matrix M = R^T with
// R = Rz(alpha) Ry(beta) Rx(gamma).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>

namespace emtc {

/// Angle wrapped into (-pi, pi].
template <typename Scalar>
Scalar wrapAngle(Scalar a) {
  const Scalar two_pi = Scalar(2 * EIGEN_PI);
  a = std::remainder(a, two_pi);  // in [-pi, pi]
  return a <= -Scalar(EIGEN_PI) ? a + two_pi : a;
}

/// The paper's matrix M(alpha, beta, gamma), element by element as printed in the paper.
template <typename Scalar>
Eigen::Matrix<Scalar, 3, 3> paperMatrix(Scalar azimuth, Scalar elevation, Scalar roll) {
  using std::cos;
  using std::sin;
  const Scalar ca = cos(azimuth), sa = sin(azimuth);
  const Scalar cb = cos(elevation), sb = sin(elevation);
  const Scalar cg = cos(roll), sg = sin(roll);
  Eigen::Matrix<Scalar, 3, 3> m;
  m << cb * ca, cb * sa, -sb,
      sg * sb * ca - cg * sa, cg * ca + sg * sb * sa, sg * cb,
      sg * sa + cg * sb * ca, cg * sb * sa - sg * ca, cg * cb;
  return m;
}

/// (azimuth, elevation, roll) from the paper's matrix: atan(M12/M11), -asin(M13), atan(M23/M33).
/// atan2 keeps the quadrant, so azimuth and roll cover (-pi, pi].
template <typename Derived>
Eigen::Matrix<typename Derived::Scalar, 3, 1> anglesFromPaperMatrix(
    const Eigen::MatrixBase<Derived>& m) {
  using Scalar = typename Derived::Scalar;
  using std::asin;
  using std::atan2;
  const Scalar s = m(0, 2) > Scalar(1) ? Scalar(1) : (m(0, 2) < Scalar(-1) ? Scalar(-1) : m(0, 2));
  return {atan2(m(0, 1), m(0, 0)), -asin(s), atan2(m(1, 2), m(2, 2))};
}

/// Sensor rotation R = M^T from paper angles (radians).
template <typename Scalar>
Eigen::Quaternion<Scalar> rotationFromPaperAngles(Scalar azimuth, Scalar elevation, Scalar roll) {
  Eigen::Matrix<Scalar, 3, 3> r = paperMatrix(azimuth, elevation, roll).transpose();
  return Eigen::Quaternion<Scalar>(r).normalized();
}

/// Seed angles (azimuth, elevation, roll) in radians of the sensor rotation q.
template <typename Scalar>
Eigen::Matrix<Scalar, 3, 1> paperAnglesFromRotation(const Eigen::Quaternion<Scalar>& q) {
  return anglesFromPaperMatrix(q.toRotationMatrix().transpose());
}

/// The scalars of exp(w) = (real, k w) for theta^2 = |w|^2 < 1 (an angle under 57 degrees, every
/// correction a tracker needs), without trigonometry: cos(theta/2) and sin(theta/2)/theta as
/// polynomials in y = theta^2/4 to y^7 (the first term left out is below 1e-18), by Estrin's
/// scheme (three levels of independent products, not a chain of seven). T is Scalar, or lanes
/// of Scalar (the batch kernel's GCC vectors): the one place the coefficients are written.
template <typename Scalar, typename T>
#if defined(__GNUC__) || defined(__clang__)
__attribute__((always_inline))  // (also into the batch kernel's AVX2 clone)
#endif
inline void expRotationSeries(const T& theta2, T& real, T& k) {
  const T y = theta2 * Scalar(0.25), y2 = y * y, y4 = y2 * y2;
  // cos(x), x = theta/2: sum (-1)^n y^n / (2n)!
  real = (Scalar(1) + Scalar(-1.0 / 2) * y) + y2 * (Scalar(1.0 / 24) + Scalar(-1.0 / 720) * y) +
         y4 * ((Scalar(1.0 / 40320) + Scalar(-1.0 / 3628800) * y) + y2 * (Scalar(1.0 / 479001600) + Scalar(-1.0 / 87178291200.0) * y));
  // sin(theta/2)/theta = (1/2) sin(x)/x: (1/2) sum (-1)^n y^n / (2n+1)!
  k = Scalar(0.5) * ((Scalar(1) + Scalar(-1.0 / 6) * y) + y2 * (Scalar(1.0 / 120) + Scalar(-1.0 / 5040) * y) +
                     y4 * ((Scalar(1.0 / 362880) + Scalar(-1.0 / 39916800) * y) +
                           y2 * (Scalar(1.0 / 6227020800.0) + Scalar(-1.0 / 1307674368000.0) * y)));
}

/// exp: rotation vector w (axis times angle, radians) to unit quaternion.
template <typename Scalar>
Eigen::Quaternion<Scalar> expRotation(const Eigen::Matrix<Scalar, 3, 1>& w) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const Scalar theta2 = w.squaredNorm();
  Scalar real, k;  // q = (real, k w)
  if (theta2 < Scalar(1)) {
    expRotationSeries<Scalar>(theta2, real, k);
  } else if (theta2 <= std::numeric_limits<Scalar>::max()) {
    const Scalar theta = sqrt(theta2);
    real = cos(theta / 2);
    k = sin(theta / 2) / theta;
  } else {
    // |w|^2 overflows (a wild calibration's correction, |w| > 1e154): the half angle from w
    // scaled by its largest component, finite for every finite w (|w|/2 <= sqrt(3) max / 2).
    const Scalar s = w.cwiseAbs().maxCoeff();
    const Eigen::Matrix<Scalar, 3, 1> u = w / s;
    const Scalar n = u.norm(), half = (s / 2) * n;
    const Eigen::Matrix<Scalar, 3, 1> v = (sin(half) / n) * u;  // sin(half) times the unit axis
    return Eigen::Quaternion<Scalar>(cos(half), v.x(), v.y(), v.z());
  }
  return Eigen::Quaternion<Scalar>(real, k * w.x(), k * w.y(), k * w.z());
}

/// log: unit quaternion to rotation vector (radians), angle in [0, pi].
template <typename Scalar>
Eigen::Matrix<Scalar, 3, 1> logRotation(const Eigen::Quaternion<Scalar>& q_in) {
  using std::atan2;
  using std::sqrt;
  // q and -q are the same rotation: take the one with non-negative real part (angle <= pi).
  const Eigen::Quaternion<Scalar> q = q_in.w() < 0 ? Eigen::Quaternion<Scalar>(-q_in.coeffs()) : q_in;
  const Scalar n2 = q.vec().squaredNorm();
  if (n2 < Scalar(1e-8)) {
    return (Scalar(2) / q.w() * (Scalar(1) - n2 / (Scalar(3) * q.w() * q.w()))) * q.vec();
  }
  const Scalar n = sqrt(n2);
  return (Scalar(2) * atan2(n, q.w()) / n) * q.vec();
}

/// Geodesic angle (radians, in [0, pi]) between two rotations.
template <typename Scalar>
Scalar rotationAngle(const Eigen::Quaternion<Scalar>& a, const Eigen::Quaternion<Scalar>& b) {
  using std::abs;
  using std::atan2;
  const Eigen::Quaternion<Scalar> d = a.conjugate() * b;
  return Scalar(2) * atan2(d.vec().norm(), abs(d.w()));
}

}  // namespace emtc
