// emtc: fitting the physics (metal) model: a few isotropic induced dipoles and image planes of
// sim/dipole_tracker.hpp's physics (the transmitter pose is given) fitted to the calibration
// table by Levenberg-Marquardt; a reading is then corrected by the forward model's inverse,
// tabulated on a dense grid (forward.hpp), so that a correction costs a trilinear look-up.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "emtc/models/common.hpp"
#include "emtc/models/physics/forward.hpp"

namespace emtc {

/// The physics model's settings: what to fit and where the transmitter is.
struct PhysicsSpec {
  int distorters = 4;  ///< induced dipoles, added one at a time
  int planes = 2;      ///< image planes, normal along the hemisphere axis
  int starts = 12;     ///< random starting places tried for each new dipole
  int iterations = 80; ///< Levenberg-Marquardt iterations per fit
  unsigned seed = 1;
  /// The transmitter pose in the table's frame (a tracker that reports in its own frame: the
  /// origin and identity, the default).
  Eigen::Vector3d transmitter_position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond transmitter_orientation = Eigen::Quaterniond::Identity();
  int grid_nodes = 24;
  double grid_extension = 0.5;

  std::string label() const { return "physics"; }
  std::string family() const { return "physics"; }
};

namespace physics_detail {

/// Parameter vector <-> PhysicsParameters: dipoles x y z chi; planes offset and strength (their
/// normals stay as started: floors, ceilings and table tops are normal to the hemisphere axis,
/// and a free normal lets Levenberg-Marquardt trade a plane for a wall it cannot see).
inline Eigen::VectorXd packPhysics(const PhysicsParameters& p) {
  Eigen::VectorXd v(4 * long(p.dipoles.size()) + 2 * long(p.planes.size()));
  long i = 0;
  for (const auto& d : p.dipoles) {
    v.segment<3>(i) = d.position;
    v[i + 3] = d.polarisability;
    i += 4;
  }
  for (const auto& pl : p.planes) {
    v[i] = pl.offset;
    v[i + 1] = pl.strength;
    i += 2;
  }
  return v;
}

inline PhysicsParameters unpackPhysics(const PhysicsParameters& shape, const Eigen::VectorXd& v) {
  PhysicsParameters p = shape;
  long i = 0;
  for (auto& d : p.dipoles) {
    d.position = v.segment<3>(i);
    d.polarisability = v[i + 3];
    i += 4;
  }
  for (auto& pl : p.planes) {
    pl.offset = v[i];
    pl.strength = v[i + 1];
    i += 2;
  }
  return p;
}

/// Weighted residuals of the table under parameters p: reported minus predicted position, and
/// the rotation vector between them times `rotation_weight` (length per radian).
inline Eigen::VectorXd physicsResiduals(const CalibrationTabled& table, const PhysicsParameters& p, double rotation_weight) {
  const PhysicsForward f(p);
  const bool o = table.hasOrientation();
  Eigen::VectorXd r((o ? 6 : 3) * long(table.size()));
  long i = 0;
  for (const auto& s : table.stations) {
    const Posed m = f.measure(s.true_pose);
    r.segment<3>(i) = m.position - s.measured.position;
    i += 3;
    if (o) {
      r.segment<3>(i) = rotation_weight * logRotation(Eigen::Quaterniond(m.orientation * s.measured.orientation.conjugate()));
      i += 3;
    }
  }
  for (long k = 0; k < r.size(); ++k)
    if (!std::isfinite(r[k])) r[k] = 1e6;  // a sensor on a dipole: a large, finite penalty
  return r;
}

/// Levenberg-Marquardt: each step minimises |J d + r|^2 + mu |D d|^2 by QR of [J; sqrt(mu) D]
/// (Marquardt's scaling D = column norms of J), never the normal equations.
inline double levenbergMarquardt(const CalibrationTabled& table, PhysicsParameters* p, double rotation_weight, int iterations) {
  Eigen::VectorXd x = packPhysics(*p);
  Eigen::VectorXd r = physicsResiduals(table, *p, rotation_weight);
  double cost = r.squaredNorm(), mu = 1e-3;
  const long n = x.size();
  for (int it = 0; it < iterations && n > 0; ++it) {
    Eigen::MatrixXd j(r.size(), n);
    for (long k = 0; k < n; ++k) {
      const double h = 1e-6 * std::max(1.0, std::abs(x[k]));
      Eigen::VectorXd xp = x, xm = x;
      xp[k] += h;
      xm[k] -= h;
      j.col(k) = (physicsResiduals(table, unpackPhysics(*p, xp), rotation_weight) -
                  physicsResiduals(table, unpackPhysics(*p, xm), rotation_weight)) / (2 * h);
    }
    Eigen::VectorXd d = j.colwise().norm().transpose().cwiseMax(1e-12);
    bool improved = false;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      Eigen::MatrixXd a(r.size() + n, n);
      a.topRows(r.size()) = j;
      a.bottomRows(n) = (std::sqrt(mu) * d).asDiagonal();
      Eigen::VectorXd rhs = Eigen::VectorXd::Zero(r.size() + n);
      rhs.head(r.size()) = -r;
      const Eigen::VectorXd step = a.householderQr().solve(rhs);
      const Eigen::VectorXd xn = x + step;
      const Eigen::VectorXd rn = physicsResiduals(table, unpackPhysics(*p, xn), rotation_weight);
      if (rn.squaredNorm() < cost) {
        const double gain = (cost - rn.squaredNorm()) / cost;
        x = xn;
        r = rn;
        cost = rn.squaredNorm();
        mu = std::max(1e-9, mu / 4);
        improved = true;
        if (gain < 1e-10) it = iterations;  // converged
      } else {
        mu *= 8;
      }
    }
    if (!improved) break;
  }
  *p = unpackPhysics(*p, x);
  return cost;
}

/// Fits every start (on all cores) and keeps the best in *p if it lowers *cost by at least 1%.
inline bool keepBestStart(const CalibrationTabled& table, std::vector<PhysicsParameters>& tries, double rotation_weight,
                          int iterations, PhysicsParameters* p, double* cost) {
  std::vector<double> costs(tries.size());
  parallelFor(tries.size(), [&](std::size_t i) { costs[i] = levenbergMarquardt(table, &tries[i], rotation_weight, iterations); });
  const std::size_t best = std::size_t(std::min_element(costs.begin(), costs.end()) - costs.begin());
  if (!(costs[best] < 0.99 * *cost)) return false;
  *p = tries[best];
  *cost = costs[best];
  return true;
}

}  // namespace physics_detail

/// Fits the physics model to the table (rotvec; position only without orientation columns).
inline FitResult<double> fitPhysics(const CalibrationTabled& table, const PhysicsSpec& po, const FitOptions& options) {
  checkTable(table, options.rotation);
  if (options.rotation == RotationMode::Euler) throw FitError("the physics model corrects orientation the rotvec way; use --rotation rotvec");
  const long per = table.hasOrientation() ? 6 : 3;
  const long params = 4L * po.distorters + 2L * po.planes;
  if (per * long(table.size()) <= params) {
    throw FitError(table.source + ": the physics model with " + std::to_string(po.distorters) + " dipoles and " + std::to_string(po.planes) +
                   " planes has " + std::to_string(params) + " parameters; " + std::to_string(table.size()) + " stations are too few");
  }
  const Eigen::AlignedBox3d box = measuredBox(table);
  PhysicsParameters p;
  p.transmitter_position = po.transmitter_position;
  p.transmitter_orientation = po.transmitter_orientation.normalized();
  p.grid_nodes = po.grid_nodes;
  p.grid_extension = po.grid_extension;
  // Hemisphere: the signed transmitter axis nearest the stations' mean direction.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& s : table.stations) mean += p.transmitter_orientation.conjugate() * (s.measured.position - p.transmitter_position);
  Eigen::Index axis;
  mean.cwiseAbs().maxCoeff(&axis);
  p.hemisphere = Eigen::Vector3d::Zero();
  p.hemisphere[axis] = mean[axis] < 0 ? -1 : 1;
  // Rotation residuals weighted so that the table's own position and rotation errors count alike.
  double sum_dp = 0, sum_dr = 0;
  for (const auto& s : table.stations) {
    sum_dp += (s.true_pose.position - s.measured.position).norm();
    sum_dr += rotationAngle(s.true_pose.orientation, s.measured.orientation);
  }
  const double rotation_weight = table.hasOrientation() && sum_dr > 0 ? sum_dp / sum_dr : 0;

  // Planes normal to the hemisphere axis: each new plane starts at several offsets (beyond the
  // stations, behind the transmitter), the best fit kept.
  const Eigen::Vector3d up = p.transmitter_orientation * p.hemisphere;  // toward the stations
  const double extent = box.diagonal().norm();
  double near = std::numeric_limits<double>::infinity(), far = -near;
  for (const auto& s : table.stations) {
    far = std::max(far, up.dot(s.measured.position));
    near = std::min(near, up.dot(s.measured.position));
  }
  const double tx_at = up.dot(p.transmitter_position);
  double cost = physics_detail::physicsResiduals(table, p, rotation_weight).squaredNorm();
  std::vector<double> offsets;
  for (double f : {0.05, 0.15, 0.3, 0.5}) {
    offsets.push_back(far + f * extent);
    offsets.push_back(std::min(tx_at, near) - f * extent);
  }
  for (int k = 0; k < po.planes; ++k) {
    std::vector<PhysicsParameters> tries(offsets.size(), p);
    for (std::size_t i = 0; i < offsets.size(); ++i) {
      PhysicsParameters::Plane pl;
      pl.normal = up;
      pl.offset = offsets[i];
      pl.strength = 0.1;
      tries[i].planes.push_back(pl);
    }
    if (!physics_detail::keepBestStart(table, tries, rotation_weight, po.iterations, &p, &cost)) break;  // another plane explains nothing more
  }
  // Dipoles one at a time: random starts in a shell around the volume (metal is outside the
  // calibrated volume), the best fit kept.
  std::mt19937 rng(po.seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < po.distorters; ++k) {
    std::vector<PhysicsParameters> tries(std::size_t(po.starts), p);
    for (auto& t : tries) {
      PhysicsParameters::Dipole d;
      Eigen::Vector3d at;
      do {
        at = box.center() + 0.5 * box.diagonal().cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng))) * 2.0;
      } while (box.contains(at) || (at - p.transmitter_position).norm() < 0.1 * extent);
      d.position = at;
      // A start that moves the readings by about a percent of the box.
      d.polarisability = 0.01 * std::pow((at - p.transmitter_position).norm(), 3);
      t.dipoles.push_back(d);
    }
    if (!physics_detail::keepBestStart(table, tries, rotation_weight, po.iterations, &p, &cost)) break;  // another dipole explains nothing more
  }
  // A last joint refinement of everything.
  cost = physics_detail::levenbergMarquardt(table, &p, rotation_weight, 2 * po.iterations);
  p.rms_residual = std::sqrt(cost / double(per * long(table.size())));
  // Position only (rotation none): the tabulated rotations are zero, the volume's cap too.
  CalibrationParts<double> parts;
  parts.order = 0;
  parts.rotation = options.rotation;
  parts.length_unit = table.length_unit;
  parts.volume = calibratedVolume(table, RotationMode::RotVec, options);
  PhysicsField<double> field = tabulatePhysics(p, parts.volume, &parts.normalization);
  if (options.rotation == RotationMode::None) {
    field = field.positionOnly();
    parts.volume = calibratedVolume(table, RotationMode::None, options);
  }
  parts.field = std::move(field);
  FitResult<double> out{Calibrationd(std::move(parts)), FitReport{}};
  FitReport& summary = out.report;
  summary.design.rows = long(table.size());
  summary.design.terms = int(4 * p.dipoles.size() + 2 * p.planes.size());
  summary.design.rank = summary.design.terms;
  summary.design.condition = std::numeric_limits<double>::quiet_NaN();
  summary.residuals_before = uncorrectedStatistics(table);
  summary.residuals_after = correctedStatistics(out.calibration, table);
  summary.settings = "physics: " + std::to_string(p.dipoles.size()) + " dipoles, " + std::to_string(p.planes.size()) +
                     " planes, weighted RMS residual " + std::to_string(p.rms_residual) + ", inverse tabulated on " +
                     std::to_string(p.grid_nodes) + "^3 nodes";
  return out;
}

}  // namespace emtc
