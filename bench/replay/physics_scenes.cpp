// bench/replay/run.sh physics_scenes: fits the physics model (default spec, the transmitter's
// pose given) to the calibration table of nine simulated scenes (cave, aurora,
// random-orientation, random scenes 1-6; stations recorded with seed 7) and prints, per scene,
// the fit time and the corrected validation points' mean and largest position error and mean
// rotation error under clamp. With EMTC_SVD_SOLVE=1 the forward model solves the simulated
// tracker the exact way (iterative eigenvectors and an SVD, DipoleTracker::fast_solve off), for
// comparing the fast solve against it in one build. Not a test; not built by CMake.
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "emtc/models/physics/fit.hpp"
#include "emtc/sim/random_scene.hpp"
#include "emtc/sim/scenarios.hpp"

using namespace emtc;

namespace {

// The simulated tracker with its fast solve switched off again after BasicPhysicsForward set it.
struct SvdSolveTracker : sim::DipoleTrackerd {
  Posed solve(const Eigen::Matrix3d& s) const {
    const_cast<SvdSolveTracker*>(this)->fast_solve = false;  // each forward model is one thread's
    return sim::DipoleTrackerd::solve(s);
  }
  Eigen::Vector3d solvePosition(const Eigen::Matrix3d& s) const {
    const_cast<SvdSolveTracker*>(this)->fast_solve = false;
    return sim::DipoleTrackerd::solvePosition(s);
  }
};

}  // namespace

int main() {
  const bool svd = std::getenv("EMTC_SVD_SOLVE") != nullptr && std::string(std::getenv("EMTC_SVD_SOLVE")) == "1";
  const std::vector<std::string> names = {"cave", "aurora", "random-orientation", "random:1", "random:2",
                                          "random:3", "random:4", "random:5", "random:6"};
  double total = 0;
  for (const std::string& n : names) {
    const sim::Scenario sc = n.rfind("random:", 0) == 0 ? sim::randomScene(unsigned(std::stoi(n.substr(7)))) : sim::makeScenario(n, 1);
    std::mt19937 rng(7);
    const CalibrationTabled table = sim::recordTable(sc, sc.calibration, rng, true, n + ".csv");
    const CalibrationTabled val = sim::recordTable(sc, sc.validation, rng, true, n + "_val.csv");
    PhysicsSpec ps;
    ps.transmitter_position = sc.transmitter.position;
    ps.transmitter_orientation = sc.transmitter.orientation;
    FitOptions fo;
    if (!table.hasOrientation()) fo.rotation = RotationMode::None;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      const FitResult<double> fit = svd ? fitPhysics<BasicPhysicsForward<SvdSolveTracker>>(table, ps, fo) : fitPhysics<PhysicsForward>(table, ps, fo);
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      total += secs;
      double ep = 0, ea = 0, mx = 0;
      for (const auto& s : val.stations) {
        const auto c = fit.calibration.correct(s.measured, OutOfVolume::Clamp);
        const double e = (c.pose.position - s.true_pose.position).norm();
        ep += e;
        mx = std::max(mx, e);
        ea += c.pose.orientation.angularDistance(s.true_pose.orientation) * 180 / EIGEN_PI;
      }
      const double k = double(val.size());
      std::printf("%-20s %4zu stations  fit %6.2f s  validation mean %.4g max %.4g %s, rotation %.3f deg\n", n.c_str(), table.size(), secs,
                  ep / k, mx, std::string(toString(sc.unit)).c_str(), ea / k);
    } catch (const std::exception& e) {
      std::printf("%-20s error: %s\n", n.c_str(), e.what());
    }
  }
  std::printf("all fits: %.1f s (%s solve)\n", total, svd ? "SVD" : "fast");
}
