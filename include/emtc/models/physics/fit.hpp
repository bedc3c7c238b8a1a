// emtc: fitting the physics (metal) model: a few isotropic induced dipoles and image planes of
// sim/dipole_tracker.hpp's physics (the transmitter pose is given) fitted to the calibration
// table by Levenberg-Marquardt; a reading is then corrected by the forward model's inverse,
// tabulated on a dense grid (forward.hpp), so that a correction costs a trilinear look-up.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "emtc/core/parallel.hpp"
#include "emtc/core/random.hpp"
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
  /// Stations the parameters are fitted on, spread over the volume (farthest-point sampling):
  /// 20 parameters learn nothing more from a thousand stations, and each costs a forward solve
  /// per residual evaluation.
  int max_stations = 150;
  /// Dipoles and planes are kept within this many volume diagonals of the volume's centre:
  /// metal far away cannot be told from a field the volume barely sees, and unbounded, a far
  /// dipole and a far plane grow to cancel each other inside the volume.
  double reach = 3.0;
  /// Given: refine these parameters (same dipoles and planes) instead of searching from scratch;
  /// the folds of cross-validation start from the whole table's fit.
  std::optional<PhysicsParameters> start;

  std::string label() const { return "physics"; }
  std::string family() const { return "physics"; }
};

namespace physics_detail {

/// Where the parameters may lie (PhysicsSpec::reach): a ball of radius `reach` about `center`.
struct PhysicsBounds {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double reach = std::numeric_limits<double>::infinity();
};

/// Parameter vector <-> PhysicsParameters, in unconstrained coordinates that keep the model
/// physical: per dipole a point q mapped radially into the ball (c + q R tanh(|q|/R) / |q|) and
/// log chi (induced dipoles are paramagnetic-like: chi > 0); per plane its offset mapped into
/// c.n +- R by tanh and atanh of its image strength (|strength| < 1: 1 is an ideal material).
/// The planes' normals stay as started: floors, ceilings and table tops are normal to the
/// hemisphere axis, and a free normal lets Levenberg-Marquardt trade a plane for a wall it
/// cannot see.
inline Eigen::VectorXd packPhysics(const PhysicsParameters& p, const PhysicsBounds& b) {
  Eigen::VectorXd v(4 * long(p.dipoles.size()) + 2 * long(p.planes.size()));
  const double r = b.reach;
  const bool bounded = std::isfinite(r);
  long i = 0;
  for (const auto& d : p.dipoles) {
    const Eigen::Vector3d rel = d.position - b.center;
    const double len = rel.norm();
    const double shrunk = std::min(len, 0.999 * r);
    v.segment<3>(i) = !bounded || len < 1e-300 ? rel : Eigen::Vector3d(rel * (r * std::atanh(shrunk / r) / len));
    v[i + 3] = std::log(std::max(d.polarisability, 1e-300));
    i += 4;
  }
  for (const auto& pl : p.planes) {
    const double rel = pl.offset - pl.normal.normalized().dot(b.center);
    v[i] = bounded ? r * std::atanh(std::clamp(rel / r, -0.999, 0.999)) : rel;
    v[i + 1] = std::atanh(std::clamp(pl.strength, -0.999, 0.999));
    i += 2;
  }
  return v;
}

inline PhysicsParameters unpackPhysics(const PhysicsParameters& shape, const Eigen::VectorXd& v, const PhysicsBounds& b) {
  PhysicsParameters p = shape;
  const double r = b.reach;
  const bool bounded = std::isfinite(r);
  long i = 0;
  for (auto& d : p.dipoles) {
    const Eigen::Vector3d q = v.segment<3>(i);
    const double len = q.norm();
    d.position = b.center + (!bounded || len < 1e-300 ? q : Eigen::Vector3d(q * (r * std::tanh(len / r) / len)));
    d.polarisability = std::exp(std::min(v[i + 3], 700.0));
    i += 4;
  }
  for (auto& pl : p.planes) {
    pl.offset = pl.normal.normalized().dot(b.center) + (bounded ? r * std::tanh(v[i] / r) : v[i]);
    pl.strength = std::tanh(v[i + 1]);
    i += 2;
  }
  return p;
}

/// Weighted residuals of the table under parameters p: reported minus predicted position, and
/// the rotation vector between them times `rotation_weight` (length per radian).
template <typename Forward = PhysicsForward>
Eigen::VectorXd physicsResiduals(const CalibrationTabled& table, const PhysicsParameters& p, double rotation_weight) {
  const Forward f(p);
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

/// When Levenberg-Marquardt stops: a step that lowers the cost by less than `relative_gain` of
/// it (SciPy's default ftol 1e-8; MINPACK's lmdif1 uses 1.5e-8), or by less than
/// `variance_share` of the residual variance s^2 = cost / (residuals - parameters). Near the
/// optimum the excess cost in units of s^2 is the squared distance to it in standard errors, so
/// a step below 1e-3 s^2 moves the parameters by about 0.03 of their own uncertainty.
struct LmStop {
  double relative_gain = 1e-8;
  double variance_share = 0;
};

/// The stop of a refinement that polishes a local optimum (the joint fits of a stage's two best
/// starts, the search's last joint fit, the folds' fits from the whole table's metal): past 1e-3
/// s^2 a step such a fit crawls along flat directions (on the CAVE 160 steps for 1.6e-5 of the
/// cost, 0.1 of a standard error). Not the stagewise starts' fits: a start's early steps are small
/// before it finds a valley.
inline constexpr LmStop kPolishStop{1e-8, 1e-3};

/// Levenberg-Marquardt: each step minimises |J d + r|^2 + mu |D d|^2 by QR of [J; sqrt(mu) D]
/// (Marquardt's scaling D = column norms of J), never the normal equations.
/// `free`: the indices of the packed parameters to move (empty: all), the rest held.
template <typename Forward = PhysicsForward>
double levenbergMarquardt(const CalibrationTabled& table, PhysicsParameters* p, double rotation_weight, int iterations,
                                 const PhysicsBounds& bounds, std::vector<long> free = {}, LmStop stop = {}) {
  Eigen::VectorXd x = packPhysics(*p, bounds);
  const PhysicsParameters shape = *p;
  Eigen::VectorXd r = physicsResiduals<Forward>(table, unpackPhysics(shape, x, bounds), rotation_weight);
  double cost = r.squaredNorm(), mu = 1e-3;
  const bool joint = free.empty();
  if (joint)
    for (long k = 0; k < x.size(); ++k) free.push_back(k);
  const long n = long(free.size());
  for (int it = 0; it < iterations && n > 0; ++it) {
    // Forward differences (as MINPACK's lmdif): one residual evaluation per parameter instead of
    // two, and a Jacobian accurate to about h, which Gauss-Newton steps do not need better.
    Eigen::MatrixXd j(r.size(), n);
    auto column = [&](std::size_t c) {
      const long k = free[c];
      const double h = 1e-7 * std::max(1.0, std::abs(x[k]));
      Eigen::VectorXd xp = x;
      xp[k] += h;
      j.col(long(c)) = (physicsResiduals<Forward>(table, unpackPhysics(shape, xp, bounds), rotation_weight) - r) / (xp[k] - x[k]);
    };
    // A joint fit's columns on all cores: the search's final refinement and the folds' fits are
    // its long serial steps (the stagewise starts already run side by side). Each column is
    // computed the same way on any thread, so the fit is the same bit for bit.
    if (joint) parallelFor(std::size_t(n), column);
    else
      for (std::size_t c = 0; c < std::size_t(n); ++c) column(c);
    Eigen::VectorXd d = j.colwise().norm().transpose().cwiseMax(1e-12);
    bool improved = false;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      Eigen::MatrixXd a(r.size() + n, n);
      a.topRows(r.size()) = j;
      a.bottomRows(n) = (std::sqrt(mu) * d).asDiagonal();
      Eigen::VectorXd rhs = Eigen::VectorXd::Zero(r.size() + n);
      rhs.head(r.size()) = -r;
      const Eigen::VectorXd step = a.householderQr().solve(rhs);
      Eigen::VectorXd xn = x;
      for (long c = 0; c < n; ++c) xn[free[std::size_t(c)]] += step[c];
      const Eigen::VectorXd rn = physicsResiduals<Forward>(table, unpackPhysics(shape, xn, bounds), rotation_weight);
      if (rn.squaredNorm() < cost) {
        const double gain = cost - rn.squaredNorm();
        const double variance = cost / double(std::max<long>(1, r.size() - x.size()));
        x = xn;
        r = rn;
        cost = rn.squaredNorm();
        mu = std::max(1e-9, mu / 4);
        improved = true;
        if (gain < stop.relative_gain * (cost + gain) || gain < stop.variance_share * variance) it = iterations;
      } else {
        mu *= 8;
      }
    }
    if (!improved) break;
  }
  *p = unpackPhysics(shape, x, bounds);
  return cost;
}

/// Fits every start (on all cores) and keeps the best in *p if it lowers *cost by at least 1%.
/// Stagewise, as in forward selection: each start moves only its new element's parameters
/// (`added`, packed indices), the others held, which costs a fifth of a joint fit once a few
/// elements are in; by successive halving (every start for an eighth of the steps, the better
/// half for the rest: most starts fall into a poor valley at once); the two best starts are then
/// refined jointly, to the polishing stop, and the better kept.
template <typename Forward = PhysicsForward>
bool keepBestStart(const CalibrationTabled& table, std::vector<PhysicsParameters>& tries, double rotation_weight,
                          int iterations, const PhysicsBounds& bounds, const std::vector<long>& added, PhysicsParameters* p, double* cost) {
  std::vector<double> costs(tries.size());
  std::vector<std::size_t> order(tries.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  // Ties by index, as a stable sort (whose temporary buffer clang's ASan takes for a mismatched free).
  auto rank = [&] { std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return costs[a] < costs[b] || (costs[a] == costs[b] && a < b); }); };
  // Successive halving: every start for an eighth of the steps, then the better half for the rest.
  const int first = std::max(5, iterations / 8);
  parallelFor(tries.size(), [&](std::size_t i) { costs[i] = levenbergMarquardt<Forward>(table, &tries[i], rotation_weight, first, bounds, added); });
  rank();
  order.resize((order.size() + 1) / 2);
  parallelFor(order.size(), [&](std::size_t i) { costs[order[i]] = levenbergMarquardt<Forward>(table, &tries[order[i]], rotation_weight, iterations - first, bounds, added); });
  rank();
  order.resize(std::min<std::size_t>(2, order.size()));
  parallelFor(order.size(), [&](std::size_t i) { costs[order[i]] = levenbergMarquardt<Forward>(table, &tries[order[i]], rotation_weight, iterations, bounds, {}, kPolishStop); });
  const std::size_t best = *std::min_element(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return costs[a] < costs[b]; });
  if (!(costs[best] < 0.99 * *cost)) return false;
  *p = tries[best];
  *cost = costs[best];
  return true;
}

}  // namespace physics_detail

/// Fits the physics model to the table (rotvec; position only without orientation columns).
template <typename Forward = PhysicsForward>  // a template only to be compiled where it is used (forward.hpp)
FitResult<double> fitPhysics(const CalibrationTabled& table, const PhysicsSpec& po, const FitOptions& options) {
  checkTable(table, options.rotation);
  if (options.rotation == RotationMode::Euler) throw FitError("the physics model corrects orientation the rotvec way; use --rotation rotvec");
  const long per = table.hasOrientation() ? 6 : 3;
  const long params = 4L * po.distorters + 2L * po.planes;
  if (per * long(table.size()) <= params) {
    throw FitError(table.source + ": the physics model with " + std::to_string(po.distorters) + " dipoles and " + std::to_string(po.planes) +
                   " planes has " + std::to_string(params) + " parameters; " + std::to_string(table.size()) + " stations are too few");
  }
  const Eigen::AlignedBox3d box = measuredBox(table);
  const double extent = box.diagonal().norm();
  physics_detail::PhysicsBounds bounds;
  bounds.center = box.center();
  bounds.reach = po.reach > 0 ? po.reach * std::max(extent, 1e-12) : std::numeric_limits<double>::infinity();
  // The parameters are fitted on a spread subset; the report's residuals use every station.
  CalibrationTabled fitted_on = table;
  if (po.max_stations > 0 && long(table.size()) > long(po.max_stations)) {
    Eigen::Matrix<double, Eigen::Dynamic, 3> at(long(table.size()), 3);
    for (std::size_t i = 0; i < table.size(); ++i) at.row(long(i)) = (table.stations[i].measured.position - box.center()).transpose();
    fitted_on.stations.clear();
    for (long i : spreadSubset(at, std::max<long>(po.max_stations, params / per + 2))) fitted_on.stations.push_back(table.stations[std::size_t(i)]);
  }
  PhysicsParameters p;
  p.transmitter_position = po.transmitter_position;
  p.transmitter_orientation = po.transmitter_orientation.normalized();
  // Hemisphere: the signed transmitter axis nearest the stations' mean direction.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& s : table.stations) mean += p.transmitter_orientation.conjugate() * (s.measured.position - p.transmitter_position);
  Eigen::Index axis;
  mean.cwiseAbs().maxCoeff(&axis);
  p.hemisphere = Eigen::Vector3d::Zero();
  p.hemisphere[axis] = mean[axis] < 0 ? -1 : 1;
  // A dipole tracker reports one hemisphere: stations on both sides of the transmitter mean the
  // transmitter is not where the spec says (a table in a room frame, --transmitter not given).
  for (const auto& s : table.stations) {
    if (p.hemisphere.dot(p.transmitter_orientation.conjugate() * (s.measured.position - p.transmitter_position)) <= 0) {
      throw FitError(table.source + ": line " + std::to_string(s.line) +
                     ": the station is on the other side of the transmitter from the rest; the physics model needs the "
                     "transmitter's pose in the table's frame (--transmitter X,Y,Z[,QW,QX,QY,QZ])");
    }
  }
  if (po.start) {
    p = *po.start;
    p.transmitter_position = po.transmitter_position;
    p.transmitter_orientation = po.transmitter_orientation.normalized();
  }
  p.grid_nodes = po.grid_nodes;
  p.grid_extension = po.grid_extension;
  // Rotation residuals weighted so that the table's own position and rotation errors count alike.
  double sum_dp = 0, sum_dr = 0;
  for (const auto& s : fitted_on.stations) {
    sum_dp += (s.true_pose.position - s.measured.position).norm();
    sum_dr += rotationAngle(s.true_pose.orientation, s.measured.orientation);
  }
  const double rotation_weight = table.hasOrientation() && sum_dr > 0 ? sum_dp / sum_dr : 0;

  double cost = 0;
  if (po.start) {
    cost = physics_detail::levenbergMarquardt<Forward>(fitted_on, &p, rotation_weight, po.iterations, bounds, {}, physics_detail::kPolishStop);
  } else {
    // Planes normal to the hemisphere axis: each new plane starts at several offsets (beyond the
    // stations, behind the transmitter), the best fit kept.
    const Eigen::Vector3d up = p.transmitter_orientation * p.hemisphere;  // toward the stations
    double near = std::numeric_limits<double>::infinity(), far = -near;
    for (const auto& s : table.stations) {
      far = std::max(far, up.dot(s.measured.position));
      near = std::min(near, up.dot(s.measured.position));
    }
    const double tx_at = up.dot(p.transmitter_position);
    cost = physics_detail::physicsResiduals<Forward>(fitted_on, p, rotation_weight).squaredNorm();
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
      const long at = 4 * long(p.dipoles.size()) + 2 * long(p.planes.size());  // the new plane's packed parameters
      if (!physics_detail::keepBestStart<Forward>(fitted_on, tries, rotation_weight, po.iterations, bounds, {at, at + 1}, &p, &cost)) break;  // another plane explains nothing more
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
          at = box.center() + 0.5 * box.diagonal().cwiseProduct(drawVector3(u, rng)) * 2.0;
        } while (box.contains(at) || (at - p.transmitter_position).norm() < 0.1 * extent);
        d.position = at;
        // A start that moves the readings by about a percent of the box.
        d.polarisability = 0.01 * std::pow((at - p.transmitter_position).norm(), 3);
        t.dipoles.push_back(d);
      }
      const long at = 4 * long(p.dipoles.size());  // the new dipole's packed parameters (dipoles come before planes)
      if (!physics_detail::keepBestStart<Forward>(fitted_on, tries, rotation_weight, po.iterations, bounds, {at, at + 1, at + 2, at + 3}, &p, &cost)) break;  // another dipole explains nothing more
    }
    // A last joint refinement of everything.
    cost = physics_detail::levenbergMarquardt<Forward>(fitted_on, &p, rotation_weight, 2 * po.iterations, bounds, {}, physics_detail::kPolishStop);
  }
  p.rms_residual = std::sqrt(cost / double(per * long(fitted_on.size())));
  // Position only (rotation none): the tabulated rotations are zero, the volume's cap too.
  CalibrationParts<double> parts;
  parts.order = 0;
  parts.rotation = options.rotation;
  parts.length_unit = table.length_unit;
  parts.volume = calibratedVolume(table, RotationMode::RotVec, options);
  PhysicsField<double> field = tabulatePhysics<Forward>(p, parts.volume, &parts.normalization);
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
  addTrainingResiduals(summary, out.calibration, table, options);
  summary.settings = "physics: " + std::to_string(p.dipoles.size()) + " dipoles, " + std::to_string(p.planes.size()) +
                     " planes, weighted RMS residual " + std::to_string(p.rms_residual) + ", inverse tabulated on " +
                     std::to_string(p.grid_nodes) + "^3 nodes";
  return out;
}

}  // namespace emtc
