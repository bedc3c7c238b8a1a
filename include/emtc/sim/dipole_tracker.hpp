// emtc::sim: a dipole-model electromagnetic tracker in a room with metal (after Raab et al. 1979).
//
// Transmitter frame: origin at the transmitter, its three coils along x, y, z. The coupling matrix
// F(p) has as column j the field at p of coil j; undistorted, F(p) = k D(p) with the dipole kernel
//     D(r) = (3 u u^T - I) / |r|^3,  u = r / |r|.
// A receiver at p with rotation R (its coils are the columns of R) measures S = R^T F(p) + noise.
// Metal adds to F, to first order (no interactions between distorters):
//   * an induced point dipole at q with 3x3 polarisability chi: coil j induces m_j = chi F(q) e_j,
//     whose field at p is D(p - q) m_j, so F += D(p - q) chi k D(q);
//   * an infinite plane n.x = c of permeable (mu -> inf) or conductive (eddy-current) material,
//     by image sources: an image transmitter at the mirror point t' with coil moments sigma P e_j,
//     P = I - 2 n n^T, sigma = -strength (permeable) or +strength (conductive), so
//     F += sigma k D(p - t') P.
// The tracker then does what a dipole-model tracker does: S^T S = F^T F gives the position
// (largest eigenvector: direction, trace: range, a configured hemisphere: the sign), and
// S F0(p_est)^-1, made orthonormal, the orientation, with F0 the undistorted model. Position and
// orientation errors therefore both come from the metal, and depend on position.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "emtc/core/calibration_table.hpp"

namespace emtc::sim {

template <typename Scalar>
using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
template <typename Scalar>
using Matrix3 = Eigen::Matrix<Scalar, 3, 3>;

/// The dipole kernel D(r) = (3 u u^T - I) / |r|^3.
template <typename Scalar>
Matrix3<Scalar> dipoleKernel(const Vector3<Scalar>& r) {
  const Scalar n2 = r.squaredNorm();
  const Scalar n = std::sqrt(n2);
  return (Scalar(3) * r * r.transpose() / n2 - Matrix3<Scalar>::Identity()) / (n2 * n);
}

/// A piece of metal small against its distance: a point dipole induced by the transmitter's field.
template <typename Scalar>
struct InducedDipole {
  Vector3<Scalar> position = Vector3<Scalar>::Zero();                ///< transmitter frame
  Matrix3<Scalar> polarisability = Matrix3<Scalar>::Zero();          ///< chi, length^3
};

/// An infinite plane of material, n.x = offset (transmitter frame), by one image transmitter.
template <typename Scalar>
struct ImagePlane {
  enum class Material { Permeable, Conductive };
  Vector3<Scalar> normal = Vector3<Scalar>::UnitZ();  ///< unit normal
  Scalar offset = 0;
  Scalar strength = 0;  ///< 0 (no effect) .. 1 (ideal material)
  Material material = Material::Permeable;
};

template <typename Scalar>
struct Metal {
  std::vector<InducedDipole<Scalar>> dipoles;
  std::vector<ImagePlane<Scalar>> planes;
};

/// The tracker: source strength, hemisphere, noise, and the metal around it.
template <typename Scalar>
class DipoleTracker {
 public:
  using V3 = Vector3<Scalar>;
  using M3 = Matrix3<Scalar>;

  Scalar k = 1;                         ///< source constant: |F| = k / r^3 on the coil axis * 2
  V3 hemisphere = V3::UnitZ();          ///< the tracker reports positions with p . hemisphere >= 0
  /// Noise floor: each element of S gets Gaussian noise of this standard deviation (units of
  /// k / length^3). The signal falls as 1/r^3, so position jitter grows as r^4, as on real
  /// trackers: for small noise the range jitter is signal_noise r^4 / (3 sqrt(6) k).
  Scalar signal_noise = 0;
  Metal<Scalar> metal;

  /// Undistorted coupling k D(p).
  M3 freeCoupling(const V3& p) const { return k * dipoleKernel(p); }

  /// Coupling with the metal.
  M3 coupling(const V3& p) const {
    M3 f = freeCoupling(p);
    for (const auto& d : metal.dipoles) f += dipoleKernel<Scalar>(p - d.position) * d.polarisability * freeCoupling(d.position);
    for (const auto& pl : metal.planes) {
      const M3 reflect = M3::Identity() - Scalar(2) * pl.normal * pl.normal.transpose();
      const V3 image = Scalar(2) * pl.offset * pl.normal;  // mirror of the transmitter (origin)
      const Scalar sigma = pl.material == ImagePlane<Scalar>::Material::Permeable ? -pl.strength : pl.strength;
      f += sigma * k * dipoleKernel<Scalar>(p - image) * reflect;
    }
    return f;
  }

  /// The receiver's signal matrix for a sensor at p with rotation r (transmitter frame), noise-free.
  M3 signal(const V3& p, const Eigen::Quaternion<Scalar>& r) const { return r.toRotationMatrix().transpose() * coupling(p); }

  /// The same with the configured noise.
  template <typename Rng>
  M3 signal(const V3& p, const Eigen::Quaternion<Scalar>& r, Rng& rng) const {
    M3 s = signal(p, r);
    if (signal_noise > 0) {
      std::normal_distribution<double> n(0, 1);
      for (int i = 0; i < 9; ++i) s.data()[i] += signal_noise * Scalar(n(rng));
    }
    return s;
  }

  /// Solve fast: the eigenvectors of S^T S in closed form (Eigen's computeDirect) rather than by
  /// QR iterations, and the nearest rotation by Newton's polar iteration rather than an SVD: about
  /// 3.5 times faster, the same to about 1e-13. For callers that solve many times and tolerate
  /// that (the physics model's forward part, most of whose fit is this solve). Off by default, so
  /// that simulated recordings stay the same bit for bit (the golden tests hash them).
  bool fast_solve = false;

  /// The position the tracker reports for signal s (transmitter frame): from S^T S = F^T F
  /// alone, so the sensor's rotation does not enter it.
  V3 solvePosition(const M3& s) const {
    const M3 sts = s.transpose() * s;
    Eigen::SelfAdjointEigenSolver<M3> eig;
    if (fast_solve) eig.computeDirect(sts);
    else eig.compute(sts);
    V3 u = eig.eigenvectors().col(2);  // largest eigenvalue: along the direction to the sensor
    if (u.dot(hemisphere) < 0) u = -u;
    // Undistorted S^T S = k^2 / r^6 (I + 3 u u^T): trace 6 k^2 / r^6.
    const Scalar range = std::pow(Scalar(6) * k * k / sts.trace(), Scalar(1) / Scalar(6));
    return range * u;
  }

  /// What the tracker reports for signal s (transmitter frame).
  Pose<Scalar> solve(const M3& s) const {
    Pose<Scalar> out;
    out.position = solvePosition(s);
    // S = R^T F0(p)  =>  R^T = S F0(p)^-1, then the nearest rotation.
    const M3 rt = s * freeCoupling(out.position).inverse();
    M3 r;
    if (fast_solve && polarByNewton(rt.transpose(), &r)) {
      out.orientation = Eigen::Quaternion<Scalar>(r).normalized();
      return out;
    }
    // Square: JacobiSVD never QR-preconditions it, so without the preconditioner the result is the
    // same and there is far less to compile in every file that includes the simulator.
    Eigen::JacobiSVD<M3, Eigen::NoQRPreconditioner> svd(rt.transpose(), Eigen::ComputeFullU | Eigen::ComputeFullV);
    M3 d = M3::Identity();
    d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? Scalar(-1) : Scalar(1);
    out.orientation = Eigen::Quaternion<Scalar>(svd.matrixU() * d * svd.matrixV().transpose()).normalized();
    return out;
  }

  /// The rotation nearest to `a` (Frobenius) as its orthogonal polar factor, by Newton's iteration
  /// X <- (X + X^-T) / 2: quadratic for det(a) > 0, a few 3x3 inverses (about 3 times faster than
  /// an SVD, the same to about 1e-14). False, for an SVD to do it, when det(a) <= 0 (the nearest
  /// rotation is then not the polar factor) or Newton has not converged in 30 steps.
  static bool polarByNewton(const M3& a, M3* rotation) {
    if (!(a.determinant() > Scalar(0))) return false;
    M3 x = a;
    for (int it = 0; it < 30; ++it) {
      const M3 next = Scalar(0.5) * (x + x.inverse().transpose());
      const Scalar change = (next - x).cwiseAbs().maxCoeff();
      x = next;
      if (!x.allFinite()) return false;
      // Quadratic: a step that changed x by d leaves an error of about d^2 / 2, so once d is below
      // the square root of 64 eps this step's x is as exact as the next one's would be.
      if (change < std::sqrt(Scalar(64) * std::numeric_limits<Scalar>::epsilon())) {
        *rotation = x;
        return true;
      }
    }
    return false;
  }

  /// Measure a sensor at true pose `truth` (transmitter frame), noise-free.
  Pose<Scalar> measure(const Pose<Scalar>& truth) const { return solve(signal(truth.position, truth.orientation)); }

  template <typename Rng>
  Pose<Scalar> measure(const Pose<Scalar>& truth, Rng& rng) const {
    return solve(signal(truth.position, truth.orientation, rng));
  }
};

using DipoleTrackerd = DipoleTracker<double>;

}  // namespace emtc::sim
