// Hand-eye near one axis (not a test; bench/replay/run.sh hand_eye_near_axis): 60 stations turned
// about the marker's z within +-1.5 rad and wobbled by eps rad about random axes, 0.2 mm / 2 mrad of
// noise; the held-out mean error of estimateHandEye against a refinement started at the truth.
#include <cstdio>
#include <random>
#include "emtc/calibration/hand_eye.hpp"
#include "emtc/calibration/registration.hpp"
#include "emtc/core/random.hpp"
using namespace emtc;
static Eigen::Quaterniond rot(const Eigen::Vector3d& w) { return expRotation(w); }
int main() {
  for (double eps : {0.0, 0.0005, 0.002, 0.005, 0.01, 0.02, 0.05, 0.2}) {
    double worst_ratio = 0, sum_est = 0, sum_or = 0;
    for (int seed = 0; seed < 20; ++seed) {
      std::mt19937 rng(seed);
      std::normal_distribution<double> g(0, 1);
      std::uniform_real_distribution<double> u(-1, 1);
      const Posed y(rot(Eigen::Vector3d(0.7, -0.4, 1.9)), Eigen::Vector3d(0.8, -0.3, 1.2));
      const Posed x(rot(Eigen::Vector3d(0.4, -0.9, 0.3)), Eigen::Vector3d(0.012, -0.048, 0.021));
      const Eigen::Quaterniond base = rot(Eigen::Vector3d(0.3, 0.2, -0.5));
      auto make = [&](int n) {
        CalibrationTabled t; t.orientation = OrientationColumns::Quaternion;
        for (int i = 0; i < n; ++i) {
          Stationd s;
          s.true_pose.position = Eigen::Vector3d(0.3 * u(rng), 0.3 * u(rng), 0.4 + 0.2 * u(rng));
          s.true_pose.orientation = (base * rot(Eigen::Vector3d(0, 0, 1.5 * u(rng))) * rot(eps * drawVector3(g, rng))).normalized();
          s.measured = y * s.true_pose * x;
          s.measured.position += 0.0002 * drawVector3(g, rng);
          s.measured.orientation = (rot(0.002 * drawVector3(g, rng)) * s.measured.orientation).normalized();
          t.stations.push_back(s);
        }
        return t;
      };
      const CalibrationTabled table = make(60), held = make(60);
      auto err = [&](const HandEyeResult& h) {
        double e = 0; for (const auto& s : held.stations) e += (h.registration().toTracker(s.true_pose).position - s.measured.position).norm();
        return e / double(held.size());
      };
      HandEyeResult start; start.tracker_from_reference = y; start.marker_from_sensor = x;
      const double e_est = err(estimateHandEye(table)), e_or = err(refineHandEye(table, start));
      sum_est += e_est; sum_or += e_or; worst_ratio = std::max(worst_ratio, e_est / e_or);
    }
    std::printf("wobble %.4f rad: mean held-out %.3f mm (from the truth %.3f mm), worst ratio %.3f over 20 seeds\n", eps, 1e3 * sum_est / 20, 1e3 * sum_or / 20, worst_ratio);
  }
}
