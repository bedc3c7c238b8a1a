// emtc: the parameters of the physics (metal) model, as the calibration file stores them.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace emtc {

/// A dipole-model tracker (sim/dipole_tracker.hpp) with a few induced dipoles and image planes,
/// all in the calibration's frame and length unit (the table's frame).
struct PhysicsParameters {
  struct Dipole {
    Eigen::Vector3d position = Eigen::Vector3d::Zero();
    double polarisability = 0;  ///< isotropic chi, length^3
  };
  struct Plane {
    Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit; the plane is normal . x = offset
    double offset = 0;
    double strength = 0;  ///< image strength: > 0 permeable (iron), < 0 conductive (eddy currents)
  };
  Eigen::Vector3d transmitter_position = Eigen::Vector3d::Zero();              ///< given, not fitted
  Eigen::Quaterniond transmitter_orientation = Eigen::Quaterniond::Identity();  ///< given, not fitted
  Eigen::Vector3d hemisphere = Eigen::Vector3d::UnitZ();  ///< the tracker's hemisphere (transmitter frame)
  std::vector<Dipole> dipoles;
  std::vector<Plane> planes;
  int grid_nodes = 24;          ///< the inverse is tabulated on this many nodes per axis
  double grid_extension = 0.5;  ///< over the stations' box grown by this fraction on every side
  double rms_residual = 0;      ///< weighted RMS residual of the fit (length unit)
};

}  // namespace emtc
