// emtc: folds for cross-validation that hold out whole regions of the volume when the stations
// are clustered (a hand-held path, a few dense patches), so that cross-validation predicts as far
// from the training stations as the node will: stations of one block of the volume are held out
// together, and the block size is the smallest at which a held-out station is, in the median, as
// far from the nearest training station as a point of the calibrated volume is from the nearest
// station. On a regular grid or a uniform cloud that is the plain station-level k-fold (block 0);
// along a path it is blocks of the path's width. (Spatial block cross-validation: Roberts et al.,
// "Cross-validation strategies for data with temporal, spatial, hierarchical, or phylogenetic
// structure", Ecography 2017.)
#pragma once

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "emtc/core/random.hpp"
#include "emtc/models/common.hpp"
#include "emtc/selection/folds.hpp"

namespace emtc {

/// How a table's folds are drawn: the block side (normalised units, [-1, 1]^3 is the calibration
/// box; 0: single stations), and the distances it was matched on.
struct FoldPlan {
  double block = 0;        ///< side of the held-out blocks; 0: station-level k-fold
  double target = 0;       ///< median distance from a point of the volume to its nearest station
  double held_out = 0;     ///< median distance from a held-out station to its nearest training station
  std::string describe() const {
    std::ostringstream s;
    s.precision(3);
    if (block == 0) s << "stations";
    else s << "blocks of " << block << " (normalised)";
    s << "; held-out distance " << held_out << " vs volume " << target;
    return s.str();
  }
};

namespace folds_detail {

inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

/// A robust upper limit of values already on a log scale (positive, heavy-tailed quantities:
/// errors, distances): the median plus 3.5 MAD-sigmas.
inline double logOutlierLimit(const std::vector<double>& logs) {
  const double med = median(logs);
  std::vector<double> dev(logs.size());
  for (std::size_t i = 0; i < logs.size(); ++i) dev[i] = std::abs(logs[i] - med);
  return med + 3.5 * 1.4826 * median(dev);
}

/// Median over stations of the distance to the nearest station of another fold.
inline double heldOutDistance(const std::vector<Eigen::Vector3d>& u, const std::vector<int>& fold) {
  std::vector<double> d;
  d.reserve(u.size());
  for (std::size_t i = 0; i < u.size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < u.size(); ++j)
      if (fold[j] != fold[i]) best = std::min(best, (u[i] - u[j]).squaredNorm());
    if (std::isfinite(best)) d.push_back(std::sqrt(best));
  }
  return median(d);
}

}  // namespace folds_detail

/// Fold of each station for blocks of side `block` (normalised units; 0: single stations): the
/// blocks of a seeded random offset lattice, dealt at random into k folds.
inline std::vector<int> blockFolds(const std::vector<Eigen::Vector3d>& u, int k, double block, unsigned seed) {
  if (block <= 0) return foldAssignment(u.size(), k, seed);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  const Eigen::Vector3d offset = drawVector3(unit, rng);
  std::map<std::tuple<long, long, long>, int> cell_of;
  std::vector<int> cell(u.size());
  for (std::size_t i = 0; i < u.size(); ++i) {
    const Eigen::Vector3d c = ((u[i].array() + 1) / block + offset.array()).floor();
    const auto key = std::make_tuple(long(c.x()), long(c.y()), long(c.z()));
    const auto it = cell_of.emplace(key, int(cell_of.size())).first;
    cell[i] = it->second;
  }
  const std::vector<int> cell_fold = foldAssignment(cell_of.size(), std::min<int>(k, int(cell_of.size())), seed + 1);
  std::vector<int> fold(u.size());
  for (std::size_t i = 0; i < u.size(); ++i) fold[i] = cell_fold[std::size_t(cell[i])];
  return fold;
}

/// The block size for `table` (see the file comment): the smallest of 0, 0.05 sqrt(2)^j, ... up
/// to 0.8 (at least 27 blocks) at which the held-out stations are, in the median, at least as far from the training
/// stations as the calibrated volume's points are from the stations.
template <typename Scalar>
FoldPlan planFolds(const CalibrationTable<Scalar>& table, int k, unsigned seed) {
  FoldPlan plan;
  if (table.size() < 4) return plan;
  const auto norm = boxNormalization(table);
  std::vector<Eigen::Vector3d> u;
  for (const auto& s : table.stations) u.push_back(norm.normalise(s.measured.position).template cast<double>());
  // The volume of the stations that are not isolated: a reading thrown far by metal next to the
  // sensor must not make the volume look empty (a robust rule on the log nearest-neighbour
  // distances, as for suspect stations).
  std::vector<double> nn(u.size(), std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < u.size(); ++i)
    for (std::size_t j = 0; j < u.size(); ++j)
      if (i != j) nn[i] = std::min(nn[i], (u[i] - u[j]).norm());
  std::vector<double> lognn(u.size());
  for (std::size_t i = 0; i < u.size(); ++i) lognn[i] = std::log(std::max(nn[i], 1e-12));
  const double limit = folds_detail::logOutlierLimit(lognn);
  const CalibrationTable<Scalar> core = selectStations(table, [&](std::size_t i) { return lognn[i] <= limit; });
  FitOptions plain;
  CalibratedVolume<Scalar> volume = calibratedVolume(core.size() >= 4 ? core : table, RotationMode::None, plain);
  volume.finish();
  // Points of the volume: a seeded uniform sample of the box, those inside the hull.
  std::mt19937 rng(seed + 104729);
  std::uniform_real_distribution<double> unit(-1, 1);
  std::vector<double> to_station;
  for (int tries = 0; tries < 20000 && to_station.size() < 1000; ++tries) {
    const Eigen::Vector3d p = drawVector3(unit, rng);
    if (!volume.contains(norm.denormalise(p.cast<Scalar>()))) continue;
    double best = std::numeric_limits<double>::infinity();
    for (const auto& s : u) best = std::min(best, (s - p).squaredNorm());
    to_station.push_back(std::sqrt(best));
  }
  plan.target = folds_detail::median(to_station);
  std::vector<double> blocks{0};
  for (double b = 0.05; b <= 0.81; b *= std::sqrt(2.0)) blocks.push_back(b);
  for (double b : blocks) {
    const std::vector<int> fold = blockFolds(u, k, b, seed);
    if (*std::max_element(fold.begin(), fold.end()) < 1) break;  // one block left: nothing to hold out
    plan.block = b;
    plan.held_out = folds_detail::heldOutDistance(u, fold);
    if (plan.held_out >= plan.target) break;
  }
  return plan;
}

/// The folds of `plan` for repeat `repeat` (a fresh lattice offset and dealing per repeat).
template <typename Scalar>
std::vector<int> plannedFolds(const CalibrationTable<Scalar>& table, const FoldPlan& plan, int k, unsigned seed) {
  const auto norm = boxNormalization(table);
  std::vector<Eigen::Vector3d> u;
  for (const auto& s : table.stations) u.push_back(norm.normalise(s.measured.position).template cast<double>());
  return blockFolds(u, k, plan.block, seed);
}

}  // namespace emtc
