// emtc: the physics (metal) model's forward part: what a dipole-model tracker with the fitted
// metal reports for a true pose, its inverse by Newton, and the inverse tabulated on a lattice.
//
// Both errors of a dipole-model tracker depend only on the sensor's position: S^T S = F^T F
// does not see the sensor's rotation, and the orientation error is a left rotation
// E(p) = polar(F(p) F0(p_est)^-1)^T, so R_meas = E R_true, which is the rotvec model.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "emtc/calibration/volume.hpp"
#include "emtc/core/parallel.hpp"
#include "emtc/core/rotation.hpp"
#include "emtc/models/physics/field.hpp"
#include "emtc/numerics/polynomial_basis.hpp"
#include "emtc/sim/dipole_tracker.hpp"

namespace emtc {

/// The forward model of PhysicsParameters: what the tracker reports for a true pose. A template
/// (on the dipole tracker simulator) only so that a file including this header compiles the
/// simulator's solvers when it uses them: every file of the library includes it through the
/// calibration reader, and few tabulate or fit. Use PhysicsForward.
template <typename Tracker = sim::DipoleTrackerd>
class BasicPhysicsForward {
 public:
  explicit BasicPhysicsForward(const PhysicsParameters& p) : p_(p) {
    tracker_.k = 1;  // the source constant cancels: metal terms scale with it
    tracker_.fast_solve = true;  // Newton and Levenberg-Marquardt here tolerate 1e-13; most of a fit is this solve
    tracker_.hemisphere = p.hemisphere;
    rt_ = p.transmitter_orientation.conjugate().toRotationMatrix();
    // Every metal term of the simulator's coupling is D(x - a) M with a and M fixed by the metal
    // (sim/dipole_tracker.hpp): a dipole at q with M = chi k D(q), a plane's image transmitter
    // with M = sigma k P. Made once here, so a reading costs one kernel per term, not two.
    for (const auto& d : p.dipoles) {
      const Eigen::Vector3d q = rt_ * (d.position - p.transmitter_position);
      sources_.push_back({q, d.polarisability * tracker_.freeCoupling(q)});
    }
    for (const auto& pl : p.planes) {
      const Eigen::Vector3d n = rt_ * pl.normal.normalized();
      const double offset = pl.offset - pl.normal.normalized().dot(p.transmitter_position);
      const Eigen::Matrix3d reflect = Eigen::Matrix3d::Identity() - 2 * n * n.transpose();
      sources_.push_back({2 * offset * n, -pl.strength * tracker_.k * reflect});  // permeable: sigma = -strength
    }
  }

  /// Reported pose (table frame) of a sensor at `truth` (table frame).
  Posed measure(const Posed& truth) const {
    const Eigen::Matrix3d r_local = rt_ * truth.orientation.toRotationMatrix();  // sensor rotation, transmitter frame
    const Posed reported = tracker_.solve(r_local.transpose() * coupling(local(truth.position)));
    Posed out(p_.transmitter_orientation * reported.orientation, p_.transmitter_orientation * reported.position + p_.transmitter_position);
    out.orientation.normalize();
    return out;
  }

  /// Reported position (table frame) of a sensor at true position `truth` (table frame), of any
  /// rotation: the position solve does not see it, and this skips the orientation's.
  Eigen::Vector3d measurePosition(const Eigen::Vector3d& truth) const {
    return p_.transmitter_orientation * tracker_.solvePosition(coupling(local(truth))) + p_.transmitter_position;
  }

  /// The reported position's Jacobian at true position `x` (table frame), by forward
  /// differences of step h from `at_x`, the reported position there: three position solves,
  /// accurate to about h, which a root-finder's steps do not need better.
  Eigen::Matrix3d positionJacobian(const Eigen::Vector3d& x, const Eigen::Vector3d& at_x, double h) const {
    Eigen::Matrix3d j;
    for (int a = 0; a < 3; ++a) {
      Eigen::Vector3d xp = x;
      xp[a] += h;
      j.col(a) = (measurePosition(xp) - at_x) / (xp[a] - x[a]);
    }
    return j;
  }

  /// The same by central differences of step h: six position solves.
  Eigen::Matrix3d positionJacobian(const Eigen::Vector3d& x, double h) const {
    Eigen::Matrix3d j;
    for (int a = 0; a < 3; ++a) {
      Eigen::Vector3d xp = x, xm = x;
      xp[a] += h;
      xm[a] -= h;
      j.col(a) = (measurePosition(xp) - measurePosition(xm)) / (2 * h);
    }
    return j;
  }

  /// False where the tracker never reports: behind its hemisphere's plane (it folds every
  /// position to the front), so no true position has that reading. The margin is rounding only.
  bool reportable(const Eigen::Vector3d& measured) const {
    const Eigen::Vector3d local = p_.transmitter_orientation.conjugate() * (measured - p_.transmitter_position);
    return local.dot(p_.hemisphere) >= -1e-12 * local.norm();
  }

  /// The true position whose reported position is `measured` (Newton on 3 unknowns, warm-started
  /// at `start`, Broyden's secant updates where it converges), and the error rotation there.
  /// Far from the root each step is Newton's with a forward-difference Jacobian (three position
  /// solves); once a step has halved the residual, the next Jacobian is Broyden's rank-one update
  /// of the last (no solve), kept while each step halves it again and replaced by Newton's step
  /// from the same point as soon as one does not. So the global phase is Newton's (a secant model
  /// far from the root wanders off where Newton finds it) and the local phase superlinear at a
  /// quarter of the solves. False when it does not converge in 30 steps, as soon as it cycles, and
  /// at once where no position is reported.
  bool invert(const Eigen::Vector3d& measured, const Eigen::Vector3d& start, Eigen::Vector3d* truth,
              Eigen::Quaterniond* error_rotation, double tolerance) const {
    // Behind the plane the solve can only fail, after all its steps: a third of the nodes of a
    // typical lattice (grown past the volume), most of the time of tabulating one.
    if (!reportable(measured)) return false;
    Eigen::Vector3d x = start;
    const double scale = std::max(1e-9, (measured - p_.transmitter_position).norm());
    const double h = 1e-6 * scale;
    Eigen::Vector3d f = measurePosition(x) - measured;
    Eigen::Matrix3d jacobian;
    bool secant = false;  // the Jacobian is Broyden's update, after a step that halved the residual
    std::array<Eigen::Vector3d, 4> last;  // the last four iterates, x_{it-1} at last[(it-1) % 4]
    for (int it = 0; it < 30; ++it) {
      if (!f.allFinite()) return false;
      if (f.norm() < tolerance) {
        Posed t;
        t.position = x;
        *truth = x;
        *error_rotation = measure(t).orientation;  // R_meas for R_true = I is E itself
        return true;
      }
      // Where no true position reports `measured` (beyond the tracker's reach, at a fold of the
      // metal's map) Newton often falls into a cycle and would only go round it to its 30th step
      // (the most of the time of tabulating a lattice grown past the volume). Cut it once x is
      // back within 1e-4 of a step of where it was 2 to 4 steps ago: an attracting cycle closes
      // geometrically, while of the converging nodes of the bundled CAVE file the nearest to a
      // cycle came to 2.9e-3 (29 times the cut; a cut at 1e-3 would leave a margin of 3).
      if (it >= 2) {
        const double stride = (x - last[std::size_t(it - 1) % 4]).norm();
        for (int period = 2; period <= std::min(4, it); ++period)
          if ((x - last[std::size_t(it - period) % 4]).norm() < 1e-4 * stride) return false;
      }
      last[std::size_t(it) % 4] = x;
      Eigen::Vector3d step, fn;
      auto take = [&] {
        step = jacobian.colPivHouseholderQr().solve(-f);
        const double cap = 0.25 * scale;  // no jumps through the transmitter
        if (step.norm() > cap) step *= cap / step.norm();
        fn = measurePosition(x + step) - measured;
      };
      if (!secant) jacobian = positionJacobian(x, f + measured, h);
      take();
      if (secant && !(fn.norm() < 0.5 * f.norm())) {  // the secant model no longer holds: Newton's step
        jacobian = positionJacobian(x, f + measured, h);
        take();
      }
      if (!step.allFinite()) return false;
      secant = fn.norm() < 0.5 * f.norm();
      jacobian += ((fn - f) - jacobian * step) * (step.transpose() / step.squaredNorm());  // Broyden: J s = df
      x += step;
      f = fn;
    }
    return false;
  }

 private:
  struct Source {
    Eigen::Vector3d at;      ///< transmitter frame
    Eigen::Matrix3d moment;  ///< its field at x is D(x - at) moment
  };

  Eigen::Vector3d local(const Eigen::Vector3d& x) const { return rt_ * (x - p_.transmitter_position); }

  /// The coupling with the metal at x (transmitter frame): the simulator's, summed in its order.
  Eigen::Matrix3d coupling(const Eigen::Vector3d& x) const {
    Eigen::Matrix3d f = tracker_.freeCoupling(x);
    for (const Source& s : sources_) {
      // D(r) M = (3 r (r^T M) / |r|^2 - M) / |r|^3, without forming D: half the multiplications.
      const Eigen::Vector3d r = x - s.at;
      const double n2 = r.squaredNorm();
      const double inv3 = 1 / (n2 * std::sqrt(n2));
      f.noalias() += ((3 * inv3 / n2) * r) * (r.transpose() * s.moment) - inv3 * s.moment;
    }
    return f;
  }

  PhysicsParameters p_;
  Tracker tracker_;
  Eigen::Matrix3d rt_;  ///< table frame to transmitter frame
  std::vector<Source> sources_;
};

using PhysicsForward = BasicPhysicsForward<>;

/// For each node of an n^3 lattice (index i + n (j + n k)), the good node nearest to it in L1
/// distance on the lattice, of equals the lowest index (itself if good; -1 if none is good). By
/// a breadth-first search from every good node at once, level by level: a node's nearest good
/// nodes are those of its neighbours one level nearer, so the lowest index among them is the
/// lowest of theirs. (A scan of the good nodes per failed node cost 29 ms of the CAVE's 24^3
/// lattice, and grows with the square of the nodes.)
inline std::vector<long> nearestGoodNode(const std::vector<char>& good, int n) {
  const long nodes = long(n) * n * n;
  std::vector<long> from(std::size_t(nodes), -1);
  std::vector<int> level(std::size_t(nodes), -1);
  std::vector<long> frontier, next;
  for (long q = 0; q < nodes; ++q)
    if (good[std::size_t(q)]) {
      from[std::size_t(q)] = q;
      level[std::size_t(q)] = 0;
      frontier.push_back(q);
    }
  for (int d = 0; !frontier.empty(); ++d) {
    next.clear();
    for (long q : frontier) {
      const long i = q % n, j = (q / n) % n, k = q / (long(n) * n);
      const long steps[6][2] = {{i > 0, -1}, {i < n - 1, 1}, {j > 0, -long(n)}, {j < n - 1, long(n)}, {k > 0, -long(n) * n}, {k < n - 1, long(n) * n}};
      for (const auto& s : steps) {
        if (!s[0]) continue;
        const std::size_t m = std::size_t(q + s[1]);
        if (level[m] < 0) {
          level[m] = d + 1;
          from[m] = from[std::size_t(q)];
          next.push_back(long(m));
        } else if (level[m] == d + 1) {
          from[m] = std::min(from[m], from[std::size_t(q)]);
        }
      }
    }
    frontier.swap(next);
  }
  return from;
}

/// The physics model's tabulated inverse over `volume`'s box (grown by p.grid_extension): per
/// node (a measured position), the position error and the rotation vector of E^-1 at the true
/// position found by Newton; `normalization` is set to the grown box. (A template for the same
/// reason as BasicPhysicsForward.)
template <typename Forward = PhysicsForward>
PhysicsField<double> tabulatePhysics(const PhysicsParameters& p, const CalibratedVolume<double>& volume,
                                            BoxNormalization<double>* normalization) {
  const Eigen::Vector3d lo = volume.box.min(), hi = volume.box.max();
  const Eigen::Vector3d grow = (hi - lo) * p.grid_extension;
  const auto norm = BoxNormalization<double>::fromBox(lo - grow, hi + grow);
  const int n = std::max(2, p.grid_nodes);
  const std::array<int, 3> nodes{{n, n, n}};
  GridField<double>::Values values = GridField<double>::Values::Zero(long(GridField<double>::nodeCount(nodes)), 6);
  GridField<double> shape(nodes, values);
  std::vector<char> ok(std::size_t(values.rows()), 0);
  const Forward forward(p);
  const double tol = 1e-10 * std::max(1.0, (hi - lo).norm());
  parallelFor(std::size_t(n), [&](std::size_t k) {
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d u(shape.nodeCoordinate(0, i), shape.nodeCoordinate(1, j), shape.nodeCoordinate(2, int(k)));
        const Eigen::Vector3d m = norm.center + u.cwiseProduct(norm.half_extent);
        Eigen::Vector3d t;
        Eigen::Quaterniond e;
        if (forward.invert(m, m, &t, &e, tol)) {
          const int row = shape.index(i, j, int(k));
          values.row(row).head<3>() = (t - m).transpose();
          values.row(row).tail<3>() = logRotation(Eigen::Quaterniond(e.conjugate())).transpose();
          ok[std::size_t(row)] = 1;
        }
      }
  });
  // Nodes where Newton failed (at the transmitter, beyond its range, behind the hemisphere) take
  // the nearest good node's values.
  const std::vector<long> from = nearestGoodNode(ok, n);
  for (long r = 0; r < values.rows(); ++r)
    if (!ok[std::size_t(r)] && from[std::size_t(r)] >= 0) values.row(r) = values.row(from[std::size_t(r)]);
  *normalization = norm;
  return PhysicsField<double>(GridField<double>(nodes, values), p);
}

#ifdef EMTC_FITTING_COMPILED
// Compiled once, in emtc::fitting (src/fitting/local_models.cpp; see
// emtc/detail/fitting_instantiations.hpp): every file that reads calibrations would otherwise
// compile the simulator's Newton solves for format-1 physics files (about 10 s each).
extern template PhysicsField<double> tabulatePhysics<PhysicsForward>(const PhysicsParameters&, const CalibratedVolume<double>&,
                                                                     BoxNormalization<double>*);
#endif

}  // namespace emtc
