// emtc calibration files: the model field of each model (keys `grid`, `lookup`, `rbf`,
// `physics`), one emit/read pair per Field alternative, dispatched by std::visit / ModelType.
#pragma once

#include <array>
#include <string>

#include "emtc/calibration/calibration.hpp"
#include "emtc/io/yaml/reader.hpp"

namespace emtc::io::yaml {

/// Gaussian-process centres a file may hold: reading one factorises the n x n correlation matrix
/// (5000: 200 MB and some seconds; emtc_fit stores one centre per station).
inline constexpr std::size_t kMaxGpCenters = 5000;

/// How far (in half-extents of the calibration box) an RBF centre may lie, and how large an RBF
/// or Gaussian-process weight may be: far beyond what any fit writes, small enough that no kernel
/// sum overflows.
inline constexpr double kMaxRbfCenterNormalised = 1e3;
inline constexpr double kMaxKernelWeight = 1e100;

// --- grid ---------------------------------------------------------------------------------
inline void emitLattice(YAML::Emitter& out, const GridField<double>& f, RotationMode mode) {
  out << YAML::Key << "nodes" << YAML::Value << YAML::Flow << YAML::BeginSeq << f.nodes()[0] << f.nodes()[1] << f.nodes()[2] << YAML::EndSeq;
  out << YAML::Key << "values" << YAML::Value;
  emitOutputColumns(out, f.values(), mode);
}

inline GridField<double> readLattice(const Reader& r, const YAML::Node& g, const std::string& key, RotationMode mode) {
  const auto nd = r.numbers(r.child(g, key, "nodes"), key + ".nodes", 3);
  std::array<int, 3> nodes{};
  for (std::size_t a = 0; a < 3; ++a) {
    if (nd[a] < 2 || nd[a] > 256 || nd[a] != double(int(nd[a]))) r.fail(key + ".nodes", g["nodes"], "nodes per axis must be integers 2..256");
    nodes[a] = int(nd[a]);
  }
  return GridField<double>(nodes, r.outputColumns(r.child(g, key, "values"), key + ".values", long(GridField<double>::nodeCount(nodes)), mode));
}

inline void emitField(YAML::Emitter&, const NoField<double>&, RotationMode) {}

inline void emitField(YAML::Emitter& out, const GridField<double>& f, RotationMode mode) {
  out << YAML::Key << "grid" << YAML::Value << YAML::BeginMap;
  emitLattice(out, f, mode);
  out << YAML::EndMap;
}

// --- lookup -------------------------------------------------------------------------------
inline void emitField(YAML::Emitter& out, const LookupField<double>& f, RotationMode mode) {
  out << YAML::Key << "lookup" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "weight" << YAML::Value << std::string(toString(f.weight()));
  out << YAML::Key << "radius" << YAML::Value << ExactNumber{f.radius()};
  out << YAML::Key << "centers" << YAML::Value;
  emitRows3(out, f.centers());
  out << YAML::Key << "values" << YAML::Value;
  emitOutputColumns(out, f.values(), mode);
  out << YAML::EndMap;
}

inline LookupField<double> readLookup(const Reader& r, const YAML::Node& root, RotationMode mode) {
  const YAML::Node l = r.child(root, "", "lookup");
  const std::string w = r.text(r.child(l, "lookup", "weight"), "lookup.weight");
  const auto weight = parseLookupWeight(w);
  if (!weight) r.fail("lookup.weight", l["weight"], "unknown weight '" + w + "' (linear, bump)");
  const double radius = r.number(r.child(l, "lookup", "radius"), "lookup.radius");
  if (!(radius > 0)) r.fail("lookup.radius", l["radius"], "must be positive");
  const auto centers = r.rows3(r.child(l, "lookup", "centers"), "lookup.centers");
  return LookupField<double>(centers, r.outputColumns(r.child(l, "lookup", "values"), "lookup.values", centers.rows(), mode), *weight, radius);
}

// --- rbf ----------------------------------------------------------------------------------
inline void emitField(YAML::Emitter& out, const RbfField<double>& f, RotationMode mode) {
  out << YAML::Key << "rbf" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "kernel" << YAML::Value << std::string(toString(f.kernel()));
  out << YAML::Key << "smoothing" << YAML::Value << ExactNumber{f.smoothing()};
  out << YAML::Key << "centers" << YAML::Value;
  emitRows3(out, f.centers());
  out << YAML::Key << "weights" << YAML::Value;
  emitOutputColumns(out, f.weights(), mode);
  out << YAML::EndMap;
}

inline RbfField<double> readRbf(const Reader& r, const YAML::Node& root, RotationMode mode) {
  const YAML::Node b = r.child(root, "", "rbf");
  const std::string kt = r.text(r.child(b, "rbf", "kernel"), "rbf.kernel");
  const auto kernel = parseRbfKernel(kt);
  if (!kernel) r.fail("rbf.kernel", b["kernel"], "unknown kernel '" + kt + "' (r, r3)");
  const double smoothing = r.number(r.child(b, "rbf", "smoothing"), "rbf.smoothing");
  const auto centers = r.rows3(r.child(b, "rbf", "centers"), "rbf.centers");
  // Centres are stations in the calibration box's normalised coordinates (within [-1, 1] when
  // fitted) and weights are corrections per kernel unit. Far beyond either, the kernel sum
  // overflows inside the volume (r^3 of a centre at 1e164 is inf, found by fuzzing) and a finite
  // reading is corrected to inf or NaN; within these bounds every term is below 1e110.
  for (long i = 0; i < centers.rows(); ++i)
    if (!(centers.row(i).cwiseAbs().maxCoeff() <= kMaxRbfCenterNormalised)) {
      r.fail("rbf.centers", b["centers"][std::size_t(i)],
             "centre " + std::to_string(i) + " lies more than " + formatExact(kMaxRbfCenterNormalised) +
                 " half-extents from the calibration box (centres are normalised coordinates, within [-1, 1] when fitted)");
    }
  const auto weights =
      r.boundedOutputColumns(r.child(b, "rbf", "weights"), "rbf.weights", centers.rows(), mode, kMaxKernelWeight, "a weight");
  return RbfField<double>(centers, weights, *kernel, smoothing);
}

// --- gp -----------------------------------------------------------------------------------
inline void emitField(YAML::Emitter& out, const GpField<double>& f, RotationMode mode) {
  out << YAML::Key << "gp" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "kernel" << YAML::Value << std::string(toString(f.kernel()));
  // One correlation for the position outputs, one for the rotation outputs.
  for (int g = 0; g < (mode == RotationMode::None ? 1 : kGpGroups); ++g) {
    const auto& h = f.hyperparameters()[std::size_t(g)];
    out << YAML::Key << (g == 0 ? "position" : "rotation") << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "lengthscales" << YAML::Value;
    emitNumbers(out, h.lengthscales.data(), 3);
    out << YAML::Key << "noise_ratio" << YAML::Value << ExactNumber{h.noise_ratio} << YAML::EndMap;
  }
  out << YAML::Key << "amplitude" << YAML::Value;
  emitNumbers(out, f.amplitude().data(), outputCount(mode));
  out << YAML::Key << "centers" << YAML::Value;
  emitRows3(out, f.centers());
  out << YAML::Key << "weights" << YAML::Value;
  emitOutputColumns(out, f.weights(), mode);
  out << YAML::EndMap;
}

inline GpField<double> readGp(const Reader& r, const YAML::Node& root, RotationMode mode) {
  const YAML::Node g = r.child(root, "", "gp");
  const std::string kt = r.text(r.child(g, "gp", "kernel"), "gp.kernel");
  const auto kernel = parseGpKernel(kt);
  if (!kernel) r.fail("gp.kernel", g["kernel"], "unknown kernel '" + kt + "' (matern52, se)");
  GpField<double>::Groups h;
  for (int grp = 0; grp < (mode == RotationMode::None ? 1 : kGpGroups); ++grp) {
    const std::string name = grp == 0 ? "position" : "rotation", key = "gp." + name;
    const YAML::Node gn = r.child(g, "gp", name);
    GpHyperparameters& hg = h[std::size_t(grp)];
    const YAML::Node ls = r.child(gn, key, "lengthscales");
    if (!ls.IsSequence() || ls.size() != 3) r.fail(key + ".lengthscales", ls, "expected 3 numbers");
    for (int a = 0; a < 3; ++a) {
      const std::string lk = key + ".lengthscales[" + std::to_string(a) + "]";
      hg.lengthscales[a] = r.number(ls[a], lk);
      if (!(hg.lengthscales[a] > 0)) r.fail(lk, ls[a], "must be positive");
    }
    hg.noise_ratio = r.number(r.child(gn, key, "noise_ratio"), key + ".noise_ratio");
    if (!(hg.noise_ratio >= 0)) r.fail(key + ".noise_ratio", gn["noise_ratio"], "must not be negative");
  }
  const YAML::Node am = r.child(g, "gp", "amplitude");
  const int k = outputCount(mode);
  if (!am.IsSequence() || am.size() != std::size_t(k)) r.fail("gp.amplitude", am, "expected " + std::to_string(k) + " numbers");
  Eigen::Matrix<double, 6, 1> amplitude = Eigen::Matrix<double, 6, 1>::Zero();
  for (int c = 0; c < k; ++c) {
    amplitude[c] = r.number(am[c], "gp.amplitude[" + std::to_string(c) + "]");
    if (!(amplitude[c] >= 0)) r.fail("gp.amplitude[" + std::to_string(c) + "]", am[c], "must not be negative");
  }
  // Reading a GP factorises its n x n correlation matrix: O(n^3) time and O(n^2) memory.
  const auto centers = r.rows3(r.child(g, "gp", "centers"), "gp.centers", kMaxGpCenters);
  // Each correlation is at most 1, so bounded weights keep the sum finite wherever the reading is.
  const auto weights =
      r.boundedOutputColumns(r.child(g, "gp", "weights"), "gp.weights", centers.rows(), mode, kMaxKernelWeight, "a weight");
  return GpField<double>(centers, weights, *kernel, h, amplitude);
}

// --- physics ------------------------------------------------------------------------------
/// The fitted metal and (format 2) the tabulated inverse, so that reading solves nothing.
inline void emitField(YAML::Emitter& out, const PhysicsField<double>& f, RotationMode mode) {
  const PhysicsParameters& ph = f.parameters();
  out << YAML::Key << "physics" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "transmitter_position" << YAML::Value;
  emitNumbers(out, ph.transmitter_position.data(), 3);
  out << YAML::Key << "transmitter_orientation" << YAML::Value;
  emitQuaternion(out, ph.transmitter_orientation);
  out << YAML::Key << "hemisphere" << YAML::Value;
  emitNumbers(out, ph.hemisphere.data(), 3);
  out << YAML::Key << "dipoles" << YAML::Value << YAML::BeginSeq;
  for (const auto& d : ph.dipoles) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "position" << YAML::Value;
    emitNumbers(out, d.position.data(), 3);
    out << YAML::Key << "polarisability" << YAML::Value << ExactNumber{d.polarisability} << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "planes" << YAML::Value << YAML::BeginSeq;
  for (const auto& pl : ph.planes) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "normal" << YAML::Value;
    emitNumbers(out, pl.normal.data(), 3);
    out << YAML::Key << "offset" << YAML::Value << ExactNumber{pl.offset};
    out << YAML::Key << "strength" << YAML::Value << ExactNumber{pl.strength} << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "grid_nodes" << YAML::Value << ph.grid_nodes;
  out << YAML::Key << "grid_extension" << YAML::Value << ExactNumber{ph.grid_extension};
  out << YAML::Key << "rms_residual" << YAML::Value << ExactNumber{ph.rms_residual};
  out << YAML::Key << "inverse" << YAML::Value << YAML::BeginMap;
  emitLattice(out, f.inverse(), mode);
  out << YAML::EndMap;
  out << YAML::EndMap;
}

inline PhysicsParameters readPhysicsParameters(const Reader& r, const YAML::Node& ph) {
  PhysicsParameters p;
  p.transmitter_position = r.vector3(ph, "physics", "transmitter_position");
  p.transmitter_orientation = r.quaternion(ph, "physics", "transmitter_orientation");
  p.hemisphere = r.vector3(ph, "physics", "hemisphere");
  const YAML::Node ds = r.child(ph, "physics", "dipoles");
  if (!ds.IsSequence()) r.fail("physics.dipoles", ds, "expected a list");
  for (std::size_t i = 0; i < ds.size(); ++i) {
    const std::string key = "physics.dipoles[" + std::to_string(i) + "]";
    PhysicsParameters::Dipole d;
    d.position = r.vector3(ds[i], key, "position");
    d.polarisability = r.number(r.child(ds[i], key, "polarisability"), key + ".polarisability");
    p.dipoles.push_back(d);
  }
  const YAML::Node ps = r.child(ph, "physics", "planes");
  if (!ps.IsSequence()) r.fail("physics.planes", ps, "expected a list");
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const std::string key = "physics.planes[" + std::to_string(i) + "]";
    PhysicsParameters::Plane pl;
    pl.normal = r.vector3(ps[i], key, "normal");
    if (std::abs(pl.normal.norm() - 1) > 1e-6) r.fail(key + ".normal", ps[i], "is not a unit vector");
    pl.offset = r.number(r.child(ps[i], key, "offset"), key + ".offset");
    pl.strength = r.number(r.child(ps[i], key, "strength"), key + ".strength");
    p.planes.push_back(pl);
  }
  p.grid_nodes = int(r.integer(r.child(ph, "physics", "grid_nodes"), "physics.grid_nodes"));
  if (p.grid_nodes < 2 || p.grid_nodes > 256) r.fail("physics.grid_nodes", ph["grid_nodes"], "must be 2..256");
  p.grid_extension = r.number(r.child(ph, "physics", "grid_extension"), "physics.grid_extension");
  const YAML::Node rms = r.optional(ph, "rms_residual");
  if (rms.IsDefined()) p.rms_residual = r.number(rms, "physics.rms_residual");
  return p;
}

/// A format-2 physics section (with its stored inverse).
inline PhysicsField<double> readPhysics(const Reader& r, const YAML::Node& root, RotationMode mode) {
  const YAML::Node ph = r.child(root, "", "physics");
  if (mode == RotationMode::Euler) r.fail("rotation", root["rotation"], "the physics model corrects orientation the rotvec way (rotvec or none)");
  PhysicsParameters p = readPhysicsParameters(r, ph);
  GridField<double> inverse = readLattice(r, r.child(ph, "physics", "inverse"), "physics.inverse", mode);
  if (inverse.nodes() != std::array<int, 3>{{p.grid_nodes, p.grid_nodes, p.grid_nodes}}) {
    r.fail("physics.inverse.nodes", ph["inverse"], "does not match physics.grid_nodes " + std::to_string(p.grid_nodes));
  }
  return PhysicsField<double>(std::move(inverse), std::move(p));
}

}  // namespace emtc::io::yaml
