// emtc::sim: random scenes for benchmarking model choice on distortions nobody tuned a method to.
//
// `randomScene(seed)` draws, from the seed alone (std::mt19937; the same seed is the same scene
// on every machine with the same standard library):
//   * scale: the working volume's size L log-uniform in [0.3, 2.5] m; lengths in metres. The
//     table is written in the tracker's own frame (transmitter at the origin, identity), as a
//     tracker reports; the volume is a box of sides L * U[0.6, 1.2] x L * U[0.6, 1.2] x
//     L * U[0.4, 1.0], centred L * U[0.8, 1.6] along the hemisphere axis (+z) from the
//     transmitter, offset sideways by up to 0.3 L.
//   * metal: 1-8 induced dipoles outside the box (L * U[0.05, 1] from its surface), each with an
//     anisotropic polarisability R diag(a) R^T (R uniform, a's ratios log-uniform in [0.2, 1]),
//     scaled so that its relative field perturbation at the box centre is log-uniform in
//     [0.005, 0.1]; with probability 0.25 one more, small object inside the volume (perturbation
//     at the centre log-uniform in [0.0005, 0.005]: large near it); 0-2 image planes behind the
//     transmitter or beyond the volume, normal within 15 degrees of the hemisphere axis, strength
//     U[0.05, 0.4], permeable or conductive.
//   * noise: range jitter at the box centre log-uniform in [1e-4, 1.5e-3] L (growing as r^4):
//     from an Aurora's 0.05 mm over a 0.5 m volume to a Flock of Birds' 2 mm over 1.5 m;
//     placement error of the stations log-uniform in [5e-5, 5e-4] L per axis and U[0.05, 0.5] deg.
//   * stations, one of four layouts with equal probability:
//       grid     the seed's coarse grid: 4-5 nodes per axis, true orientation 0, the farthest
//                ~10% of stations beyond the tracker's workable range dropped;
//       cloud    150-600 uniformly random poses in the box (a reference tracker, waved);
//       robot    a regular grid of 5-9 nodes per axis, one of four tool orientations per node;
//       path     a hand-held path: 200-800 samples of a smooth random curve through the box,
//                orientation turning slowly.
//   * validation: 300 uniformly random poses in the box shrunk by 5% per side (the same workable
//     range applies).
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "emtc/sim/scenarios.hpp"

namespace emtc::sim {

namespace random_detail {

template <typename Rng>
double logUniform(Rng& rng, double lo, double hi) {
  std::uniform_real_distribution<double> u(std::log(lo), std::log(hi));
  return std::exp(u(rng));
}

template <typename Rng>
double uniform(Rng& rng, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  return u(rng);
}

template <typename Rng>
int uniformInt(Rng& rng, int lo, int hi) {
  std::uniform_int_distribution<int> u(lo, hi);
  return u(rng);
}

/// |D(c - q) chi D(q)| / |D(c)| for chi = I: the relative perturbation per unit polarisability.
inline double perturbationPerChi(const Eigen::Vector3d& centre, const Eigen::Vector3d& q) {
  return (dipoleKernel<double>(centre - q) * dipoleKernel<double>(q)).norm() / dipoleKernel<double>(centre).norm();
}

/// A point at `gap` from the box's surface, in a uniformly random direction from its centre.
template <typename Rng>
Eigen::Vector3d outsideBox(const Eigen::AlignedBox3d& box, double gap, Rng& rng) {
  const Eigen::Vector3d dir = detail::uniformRotation(rng) * Eigen::Vector3d::UnitX();
  const Eigen::Vector3d half = box.sizes() / 2;
  // Distance from the centre to the surface along dir.
  double t = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a)
    if (std::abs(dir[a]) > 1e-12) t = std::min(t, half[a] / std::abs(dir[a]));
  return box.center() + (t + gap) * dir;
}

}  // namespace random_detail

/// A random scene (see the file comment for the distribution), named "random-<seed>". The layout
/// drawn is in the description.
inline Scenario randomScene(unsigned seed) {
  using namespace random_detail;
  std::mt19937 rng(seed * 7919u + 17u);
  Scenario sc;
  sc.name = "random-" + std::to_string(seed);
  sc.unit = LengthUnit::Metre;
  sc.tracker.k = 1;
  sc.tracker.hemisphere = Eigen::Vector3d::UnitZ();
  const double L = logUniform(rng, 0.3, 2.5);
  // (Each vector drawn z first, as core/random.hpp explains.)
  const double sz = uniform(rng, 0.4, 1.0), sy = uniform(rng, 0.6, 1.2), sx = uniform(rng, 0.6, 1.2);
  const Eigen::Vector3d sides(L * sx, L * sy, L * sz);
  const double cz = uniform(rng, 0.8, 1.6), cy = uniform(rng, -0.3, 0.3), cx = uniform(rng, -0.3, 0.3);
  Eigen::Vector3d centre(cx * L, cy * L, L * cz);
  centre.z() = std::max(centre.z(), sides.z() / 2 + 0.25 * L);  // the volume stays clear of the transmitter
  const Eigen::AlignedBox3d box(centre - sides / 2, centre + sides / 2);

  // Metal.
  const int dipoles = uniformInt(rng, 1, 8);
  for (int k = 0; k < dipoles; ++k) {
    Eigen::Vector3d q;
    do {
      q = outsideBox(box, L * uniform(rng, 0.05, 1.0), rng);
    } while (q.norm() < 0.2 * L);  // not on the transmitter
    const Eigen::Matrix3d r = detail::uniformRotation(rng).toRotationMatrix();
    const double az = logUniform(rng, 0.2, 1), ay = logUniform(rng, 0.2, 1);
    const Eigen::Vector3d a(1, ay, az);
    const double chi = logUniform(rng, 0.005, 0.1) / perturbationPerChi(centre, q);
    sc.tracker.metal.dipoles.push_back({q, chi * r * a.asDiagonal() * r.transpose()});
  }
  bool near_field = uniform(rng, 0, 1) < 0.25;
  if (near_field) {
    const double qz = uniform(rng, 0.15, 0.85), qy = uniform(rng, 0.15, 0.85), qx = uniform(rng, 0.15, 0.85);
    const Eigen::Vector3d q = box.min() + Eigen::Vector3d(qx, qy, qz).cwiseProduct(sides);
    const double chi = logUniform(rng, 0.0005, 0.005) / perturbationPerChi(centre, q);
    sc.tracker.metal.dipoles.push_back({q, detail::isotropic(chi)});
  }
  const int planes = uniformInt(rng, 0, 2);
  for (int k = 0; k < planes; ++k) {
    ImagePlane<double> pl;
    const double tilt = uniform(rng, 0, 15) * EIGEN_PI / 180, az = uniform(rng, 0, 2 * EIGEN_PI);
    pl.normal = Eigen::Vector3d(std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az), std::cos(tilt));
    const bool behind = uniform(rng, 0, 1) < 0.5;
    // Offset along the normal: behind the transmitter or beyond the far face of the volume.
    pl.offset = behind ? -L * uniform(rng, 0.1, 0.8) : box.max().z() + L * uniform(rng, 0.1, 0.8);
    pl.strength = uniform(rng, 0.05, 0.4);
    pl.material = uniform(rng, 0, 1) < 0.5 ? ImagePlane<double>::Material::Permeable : ImagePlane<double>::Material::Conductive;
    sc.tracker.metal.planes.push_back(pl);
  }

  // Noise: range jitter sigma_r = signal_noise r^4 / (3 sqrt(6) k) at the box centre.
  const double jitter = logUniform(rng, 1e-4, 1.5e-3) * L;
  sc.tracker.signal_noise = jitter * 3 * std::sqrt(6.0) / std::pow(centre.norm(), 4);
  sc.placement_position = logUniform(rng, 5e-5, 5e-4) * L;
  sc.placement_angle_deg = uniform(rng, 0.05, 0.5);

  // Stations.
  const int layout = uniformInt(rng, 0, 3);
  std::string layout_text;
  auto lattice = [&](int n) {
    std::vector<Pose<double>> g;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k) {
          Pose<double> p;
          p.position = box.min() + Eigen::Vector3d(i, j, k).cwiseProduct(sides) / double(n - 1);
          g.push_back(p);
        }
    return g;
  };
  if (layout == 0) {
    const int n = uniformInt(rng, 4, 5);
    sc.calibration = lattice(n);
    // Workable range: the farthest ~10% of the grid's stations report beyond it.
    std::vector<double> ranges;
    for (const auto& p : sc.calibration) ranges.push_back(p.position.norm());
    std::sort(ranges.begin(), ranges.end());
    sc.workable_range = ranges[std::size_t(0.9 * double(ranges.size() - 1))] * 1.001;
    layout_text = "grid: " + std::to_string(n) + "^3 seed-style grid, true orientation 0, stations beyond the workable range dropped";
  } else if (layout == 1) {
    const int n = uniformInt(rng, 150, 600);
    sc.calibration = detail::randomPoses(n, box.min(), box.max(), true, rng);
    layout_text = "cloud: " + std::to_string(n) + " random poses";
  } else if (layout == 2) {
    const int n = uniformInt(rng, 5, 9);
    sc.calibration = lattice(n);
    Eigen::Quaterniond tools[4];
    for (auto& t : tools) t = detail::uniformRotation(rng);
    for (std::size_t i = 0; i < sc.calibration.size(); ++i) sc.calibration[i].orientation = tools[i % 4];
    layout_text = "robot: " + std::to_string(n) + "^3 regular grid, four tool orientations";
  } else {
    const int n = uniformInt(rng, 200, 800);
    // A smooth curve: per axis a sum of three sinusoids of random frequency and phase, mapped
    // into the box; orientation the exponential of another such curve.
    double f[6][3], ph[6][3];
    for (int a = 0; a < 6; ++a)
      for (int h = 0; h < 3; ++h) {
        f[a][h] = uniform(rng, 0.5, 4.0);
        ph[a][h] = uniform(rng, 0, 2 * EIGEN_PI);
      }
    for (int i = 0; i < n; ++i) {
      const double t = 2 * EIGEN_PI * double(i) / double(n);
      Eigen::Matrix<double, 6, 1> c;
      for (int a = 0; a < 6; ++a) {
        c[a] = 0;
        for (int h = 0; h < 3; ++h) c[a] += std::sin(f[a][h] * t + ph[a][h]) / 3;
      }
      Pose<double> p;
      p.position = centre + 0.5 * sides.cwiseProduct(c.head<3>());
      p.orientation = expRotation(Eigen::Vector3d(2.5 * c.tail<3>()));
      sc.calibration.push_back(p);
    }
    layout_text = "path: " + std::to_string(n) + " samples of a hand-held path";
  }
  sc.validation = detail::randomPoses(300, box.min() + 0.05 * sides, box.max() - 0.05 * sides, true, rng);
  sc.description = "random scene " + std::to_string(seed) + " (include/emtc/sim/random_scene.hpp), L = " + std::to_string(L) +
                   " m, " + std::to_string(dipoles) + " dipoles" + (near_field ? " + 1 inside the volume" : "") + ", " +
                   std::to_string(planes) + " planes; " + layout_text + "; 300 random validation poses";
  return sc;
}

}  // namespace emtc::sim
