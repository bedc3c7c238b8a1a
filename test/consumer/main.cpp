// Uses only emtc::emtc (Eigen, no yaml-cpp): fit a table in memory with the paper's polynomial and
// correct one pose (<emtc/fitting.hpp> has every model, at twice the compile time).
#include <emtc/models/polynomial/fit.hpp>
#include <iostream>

int main() {
  emtc::CalibrationTabled table;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k) {
        emtc::Stationd s;
        s.measured.position = Eigen::Vector3d(i, j, k);
        s.true_pose.position = s.measured.position * 1.1 + Eigen::Vector3d(0.5, 0, 0);
        table.stations.push_back(s);
      }
  const emtc::Calibrationd cal = emtc::fitPolynomial(table, {1}, {emtc::RotationMode::None}).calibration;
  const Eigen::Vector3d c = cal.correctPosition(Eigen::Vector3d(1, 2, 3));
  const double err = (c - Eigen::Vector3d(1.6, 2.2, 3.3)).norm();
  std::cout << "corrected (" << c.transpose() << "), error " << err << "\n";
  return err < 1e-12 ? 0 : 1;
}
