// emtc: compiling a calibration: its exact model tabulated on a tricubic lattice (lattice.hpp)
// whose resolution is chosen by the deviation it measures, so that the node corrects with any
// model in O(1).
//
// The lattice spans the calibrated volume (box grown by its margin) plus `margin` of its extent
// on every side, so that every reading the volume accepts, and every clamped one, is covered;
// readings beyond it (only under `extrapolate`) go to the exact model. The deviation is measured
// against the exact model over a check set: a Halton sequence filling the lattice's box, the
// centre of every lattice cell (where Catmull-Rom interpolation is worst), and the stations of
// the calibration's error model. It must be at most `of_largest` of the model's largest correction
// over the check set and at most `of_held_out` of its held-out error (the error model's rms),
// separately for position and rotation; the cells grow until it is, up to `max_cells` on the
// longest axis, beyond which the calibration stays exact (and says so).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "emtc/calibration/calibration.hpp"
#include "emtc/core/parallel.hpp"

namespace emtc {

struct CompileOptions {
  double of_largest = 0.01;    ///< deviation at most this fraction of the largest correction
  double of_held_out = 0.1;    ///< ... and of the held-out (cross-validated) error
  double margin = 0.05;        ///< of the volume's extent, added on every side
  int first_cells = 16;        ///< cells on the longest axis of the first try
  int max_cells = 48;          ///< at most this many (about 140,000 nodes, 6.7 MB in double)
  long check_points = 16384;   ///< Halton points, besides the cell centres and stations
};

template <typename Scalar>
struct CompileResult {
  Calibration<Scalar> calibration;  ///< compiled when `compiled`, else the exact calibration
  bool compiled = false;
  CompiledDeviation deviation;      ///< of the last lattice tried (compiled or not)
  std::array<int, 3> cells{{0, 0, 0}};
  int attempts = 0;
  std::string note;                 ///< one line for a log: what was done and why
};

/// Whether a model's exact correction grows with its size (and so is worth compiling): not the
/// polynomial, nor the grid and physics models, which are lattices already.
inline bool worthCompiling(ModelType m) { return m == ModelType::Lookup || m == ModelType::Rbf || m == ModelType::Gp || m == ModelType::Ensemble; }

namespace detail {

inline double radicalInverse(long i, int base) {
  double f = 1, r = 0;
  for (; i > 0; i /= base) {
    f /= base;
    r += f * double(i % base);
  }
  return r;
}

/// The exact six error values at normalised points (all cores, fixed chunks: reproducible); with
/// members, only those ensemble members' weighted part of them.
template <typename Scalar>
std::vector<Eigen::Matrix<Scalar, 6, 1>> exactAt(const Calibration<Scalar>& exact, const std::vector<Eigen::Matrix<Scalar, 3, 1>>& u,
                                                 const std::vector<int>* members = nullptr) {
  std::vector<Eigen::Matrix<Scalar, 6, 1>> e(u.size());
  constexpr std::size_t kChunk = 2048;
  const BoxNormalization<Scalar>& nz = exact.normalization();
  const EnsembleField<Scalar>* ensemble = std::get_if<EnsembleField<Scalar>>(&exact.field());
  parallelFor((u.size() + kChunk - 1) / kChunk, [&](std::size_t c) {
    for (std::size_t i = c * kChunk; i < std::min(u.size(), (c + 1) * kChunk); ++i) {
      const Eigen::Matrix<Scalar, 3, 1> p = nz.denormalise(u[i]);
      if (!members) {
        e[i] = exact.exactErrorAt(p);
        continue;
      }
      e[i].setZero();
      for (const int k : *members) ensemble->addMemberTo(std::size_t(k), p, e[i].data());
    }
  });
  return e;
}

/// Why a cubic lattice cannot follow a calibration's field within 1% however fine it is (empty:
/// it can): the look-up's field has a kink at every station and a jump where the nearest one
/// takes over, an RBF of the linear kernel a cone at every centre, and grids and physics models
/// (trilinear) a kink at every cell face. Decided by construction, so that no lattice of 48 cells
/// is built and measured only to be refused (measured on the CAVE: a linear RBF still 6 times the
/// tolerance off at 48 cells).
template <typename Scalar>
std::string kinkedField(const Calibration<Scalar>& c) {
  switch (c.modelType()) {
    case ModelType::Lookup: return "the look-up's field has a kink at every station and a jump where the nearest one takes over";
    case ModelType::Grid:
    case ModelType::Physics: return "a trilinear grid has a kink at every cell face";
    case ModelType::Rbf:
      if (std::get<RbfField<Scalar>>(c.field()).kernel() == RbfKernel::Linear) return "an RBF of the linear kernel has a cone at every centre";
      return {};
    default: return {};
  }
}

/// The members of an ensemble that a lattice leaves to themselves, evaluated exactly beside it:
/// those with a kinked field (above).
template <typename Scalar>
std::vector<int> membersKeptExact(const Calibration<Scalar>& c) {
  std::vector<int> kept;
  if (const auto* ensemble = std::get_if<EnsembleField<Scalar>>(&c.field())) {
    for (std::size_t k = 0; k < ensemble->members().size(); ++k) {
      if (!kinkedField(ensemble->members()[k]).empty()) kept.push_back(int(k));
    }
  }
  return kept;
}

}  // namespace detail

/// The calibration compiled to a tricubic lattice that meets the tolerances, or the exact
/// calibration with compiled = false, the reason in note and in its notCompiled() (so that the
/// file written says so and no reader tries again). A model not worth compiling is returned as
/// it is. Of an ensemble, the grid, physics and look-up members stay exact beside the lattice.
template <typename Scalar>
CompileResult<Scalar> compileCalibration(const Calibration<Scalar>& calibration, const CompileOptions& o = {}) {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Vector6 = Eigen::Matrix<Scalar, 6, 1>;
  CompileResult<Scalar> r;
  r.calibration = calibration.exact();
  if (!worthCompiling(calibration.modelType())) {
    r.calibration = calibration;
    r.note = "model " + std::string(toString(calibration.modelType())) + " corrects in O(1) already; not compiled";
    return r;
  }
  const Calibration<Scalar> exact = calibration.exact();
  // Given up: the exact calibration, marked so that a reader does not try again.
  auto giveUp = [&](std::string why) {
    r.note = "not compiled: " + why + "; the exact model is used";
    r.calibration = exact.withNotCompiled(r.note);
    return r;
  };
  // A kinked field is not tabulated; an ensemble's kinked members stay exact beside the lattice
  // of the rest, which is worth it only when the rest holds a model that costs per station.
  if (const std::string why = detail::kinkedField(exact); !why.empty()) return giveUp(why + ": no cubic lattice follows it");
  const std::vector<int> kept_exact = detail::membersKeptExact(exact);
  if (const auto* ensemble = std::get_if<EnsembleField<Scalar>>(&exact.field())) {
    // (The same two predicates as for a whole calibration: a member not kept exact whose own
    // correction grows with its size.)
    bool worth = false;
    for (std::size_t k = 0; k < ensemble->members().size(); ++k) {
      const bool kept = std::find(kept_exact.begin(), kept_exact.end(), int(k)) != kept_exact.end();
      worth = worth || (!kept && worthCompiling(ensemble->members()[k].modelType()));
    }
    if (!worth) {
      return giveUp("no member of the ensemble that a lattice would make cheaper (an RBF of the cubic kernel or a GP; kinked members stay exact)");
    }
  }
  const CalibratedVolume<Scalar>& v = exact.volume();
  const BoxNormalization<Scalar>& nz = exact.normalization();
  const Vector3 grown_lo = v.box.min().array() - Scalar(v.margin), grown_hi = v.box.max().array() + Scalar(v.margin);
  if (v.box.isEmpty() || !grown_lo.allFinite() || !grown_hi.allFinite()) return giveUp("the calibrated volume is empty");
  // A flat axis (every station in one plane) gets 5% of the longest extent, so that readings
  // near the plane are covered.
  const Vector3 extent = (grown_hi - grown_lo).cwiseMax(Vector3::Constant(Scalar(0.05) * (grown_hi - grown_lo).maxCoeff()));
  if (!(extent.minCoeff() > Scalar(0))) return giveUp("the calibrated volume is a single point");
  const Vector3 middle = (grown_lo + grown_hi) * Scalar(0.5), half = (Scalar(0.5) + Scalar(o.margin)) * extent;
  const Vector3 lo = nz.normalise(Vector3(middle - half)), hi = nz.normalise(Vector3(middle + half));
  const Vector3 span = hi - lo;

  // The check set, and the exact values there.
  std::vector<Vector3> check;
  for (long i = 1; i <= o.check_points; ++i) {
    check.push_back(lo + span.cwiseProduct(Vector3(Scalar(detail::radicalInverse(i, 2)), Scalar(detail::radicalInverse(i, 3)),
                                                   Scalar(detail::radicalInverse(i, 5)))));
  }
  if (exact.errorModel()) {
    for (const Eigen::Vector3d& s : exact.errorModel()->stations) {
      const Vector3 u = nz.normalise(s.template cast<Scalar>());
      if ((u.array() >= lo.array()).all() && (u.array() <= hi.array()).all()) check.push_back(u);
    }
  }
  // What the lattice must reproduce: the exact values less those of the members kept exact.
  auto tabulated = [&](const std::vector<Vector3>& at, std::vector<Vector6>* full = nullptr) {
    std::vector<Vector6> e = detail::exactAt(exact, at);
    if (full) *full = e;
    if (!kept_exact.empty()) {
      const std::vector<Vector6> kept = detail::exactAt(exact, at, &kept_exact);
      for (std::size_t i = 0; i < e.size(); ++i) e[i] -= kept[i];
    }
    return e;
  };
  std::vector<Vector6> check_full;
  const std::vector<Vector6> check_exact = tabulated(check, &check_full);
  const bool rotation = exact.rotationMode() != RotationMode::None;
  double largest_p = 0, largest_r = 0;
  for (const Vector6& e : check_full) {
    largest_p = std::max(largest_p, double(e.template head<3>().norm()));
    largest_r = std::max(largest_r, double(e.template tail<3>().norm()));
  }
  CompiledDeviation tol;
  tol.position_tolerance = o.of_largest * largest_p;
  tol.rotation_tolerance = rotation ? o.of_largest * largest_r : std::numeric_limits<double>::infinity();
  if (const auto& em = exact.errorModel()) {
    if (std::isfinite(em->position_rms)) tol.position_tolerance = std::min(tol.position_tolerance, o.of_held_out * em->position_rms);
    if (rotation && std::isfinite(em->rotation_rms)) tol.rotation_tolerance = std::min(tol.rotation_tolerance, o.of_held_out * em->rotation_rms);
  }

  // Physical extent decides the cells per axis, so that cells are about cubes in the tracker frame.
  const Vector3 physical = span.cwiseProduct(nz.half_extent);
  const Scalar longest = physical.maxCoeff();
  int n = std::max(2, std::min(o.first_cells, o.max_cells));
  for (;;) {
    ++r.attempts;
    std::array<int, 3> cells;
    for (int a = 0; a < 3; ++a) cells[std::size_t(a)] = std::max(2, int(std::ceil(double(n) * double(physical[a] / longest) - 1e-9)));
    const Vector3 step = span.cwiseQuotient(Vector3(Scalar(cells[0]), Scalar(cells[1]), Scalar(cells[2])));
    std::vector<Vector3> nodes;
    nodes.reserve(TricubicLattice<Scalar>::nodeCount(cells));
    for (int k = 0; k < cells[2] + 3; ++k)
      for (int j = 0; j < cells[1] + 3; ++j)
        for (int i = 0; i < cells[0] + 3; ++i) nodes.push_back(lo + Vector3(Scalar(i - 1), Scalar(j - 1), Scalar(k - 1)).cwiseProduct(step));
    const std::vector<Vector6> node_exact = tabulated(nodes);
    typename TricubicLattice<Scalar>::Values values(long(nodes.size()), 6);
    for (std::size_t i = 0; i < nodes.size(); ++i) values.row(long(i)) = node_exact[i].transpose();
    std::vector<Vector3> centres;
    for (int k = 0; k < cells[2]; ++k)
      for (int j = 0; j < cells[1]; ++j)
        for (int i = 0; i < cells[0]; ++i) centres.push_back(lo + Vector3(Scalar(i + 0.5), Scalar(j + 0.5), Scalar(k + 0.5)).cwiseProduct(step));
    const std::vector<Vector6> centre_exact = tabulated(centres);
    TricubicLattice<Scalar> lattice(lo, hi, cells, std::move(values), tol);
    CompiledDeviation d = tol;
    auto measure = [&](const std::vector<Vector3>& at, const std::vector<Vector6>& want) {
      for (std::size_t i = 0; i < at.size(); ++i) {
        Vector6 e;
        lattice.evaluate(at[i].cwiseMax(lo).cwiseMin(hi), e.data());
        const Vector6 diff = e - want[i];
        d.max_position = std::max(d.max_position, double(diff.template head<3>().norm()));
        if (rotation) d.max_rotation = std::max(d.max_rotation, double(diff.template tail<3>().norm()));
      }
      d.check_points += long(at.size());
    };
    measure(check, check_exact);
    measure(centres, centre_exact);
    r.deviation = d;
    r.cells = cells;
    auto ratio = [](double dev, double limit) { return dev <= limit ? (limit > 0 ? dev / limit : 0.0) : (limit > 0 ? dev / limit : INFINITY); };
    const double over = std::max(ratio(d.max_position, tol.position_tolerance), rotation ? ratio(d.max_rotation, tol.rotation_tolerance) : 0.0);
    const std::string shape = std::to_string(cells[0]) + "x" + std::to_string(cells[1]) + "x" + std::to_string(cells[2]);
    if (over <= 1) {
      r.calibration = exact.withCompiled(std::make_shared<const TricubicLattice<Scalar>>(lo, hi, cells, lattice.values(), d), kept_exact);
      r.compiled = true;
      r.note = "compiled to a tricubic lattice of " + shape + " cells, deviation from the exact model at most " +
               std::to_string(d.max_position) + " " + std::string(toString(exact.lengthUnit())) + " and " + std::to_string(d.max_rotation * 180 / M_PI) +
               " deg over " + std::to_string(d.check_points) + " check points";
      if (!kept_exact.empty()) r.note += "; " + std::to_string(kept_exact.size()) + " kinked ensemble member(s) kept exact beside it";
      return r;
    }
    if (n >= o.max_cells || !std::isfinite(over)) {
      return giveUp("a lattice of " + shape + " cells still deviates " + std::to_string(over) + " times the tolerance from the exact model");
    }
    // Catmull-Rom's error falls as h^3: aim just past the tolerance, at least 4 cells more.
    n = std::min(o.max_cells, std::max(n + 4, int(std::ceil(double(n) * std::cbrt(over) * 1.15))));
  }
}

/// A calibration as a node corrects with it: with `exact`, the model itself; else its compiled
/// form, compiling it here when it is worth it, has none and was not given up on before (note
/// says what was done; empty when nothing was). Deterministic: a program that does the same gets the same numbers.
template <typename Scalar>
Calibration<Scalar> forCorrection(const Calibration<Scalar>& c, bool exact, std::string* note = nullptr) {
  if (note) note->clear();
  if (exact) return c.compiled() ? c.exact() : c;
  if (c.compiled() || !worthCompiling(c.modelType()) || !c.notCompiled().empty()) return c;
  CompileResult<Scalar> r = compileCalibration(c);
  if (note) *note = r.note;
  return std::move(r.calibration);
}

}  // namespace emtc
