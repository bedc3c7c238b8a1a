// emtc: a calibration table, tracker readings at stations whose true pose is known.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "emtc/core/pose.hpp"
#include "emtc/core/units.hpp"

namespace emtc {

/// Where a table's orientations came from.
enum class OrientationColumns {
  None,        ///< positions only
  Quaternion,  ///< true_q*, meas_q* columns
  PaperAngles,  ///< true_/meas_ azimuth, elevation, roll in degrees (the paper's convention)
};

/// One station: where the sensor truly was, and what the tracker reported there.
template <typename Scalar>
struct Station {
  Pose<Scalar> true_pose;
  Pose<Scalar> measured;
  int line = 0;  ///< line in the source file, 0 if none
};

template <typename Scalar>
struct CalibrationTable {
  std::string source;  ///< file name, for messages
  LengthUnit length_unit = LengthUnit::Metre;
  OrientationColumns orientation = OrientationColumns::None;
  std::vector<Station<Scalar>> stations;

  bool hasOrientation() const { return orientation != OrientationColumns::None; }
  std::size_t size() const { return stations.size(); }
};

using CalibrationTabled = CalibrationTable<double>;
using CalibrationTablef = CalibrationTable<float>;
/// The stations of `table` for which keep(index) is true, with the table's source, unit and
/// orientation columns (folds of a cross-validation, subsets of a learning curve).
template <typename Scalar, typename Keep>
CalibrationTable<Scalar> selectStations(const CalibrationTable<Scalar>& table, Keep&& keep) {
  CalibrationTable<Scalar> out;
  out.source = table.source;
  out.length_unit = table.length_unit;
  out.orientation = table.orientation;
  for (std::size_t i = 0; i < table.size(); ++i)
    if (keep(i)) out.stations.push_back(table.stations[i]);
  return out;
}

using Stationd = Station<double>;
using Stationf = Station<float>;

}  // namespace emtc
