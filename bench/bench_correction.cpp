// emtc benchmarks: pose correction against a plain baseline written the way the paper's equations
// read (std::pow per term, one sum per output, Euler trigonometry), and fit time against station
// count. Ratios are printed at the end, from runs in this same process.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "emtc/calibration/compile.hpp"
#include "emtc/core/random.hpp"
#include "emtc/fitting.hpp"
#include "emtc/numerics/gemm.hpp"
#include "emtc/stream/tf_corrector.hpp"
#include "recording_reporter.hpp"

namespace {

using namespace emtc;

// --- the baseline: the paper's equations, term by term ---------------------------------------
struct SeedBaseline {
  std::vector<std::array<int, 3>> powers;
  std::vector<double> c[6];
  Eigen::Vector3d center, half_extent;
  RotationMode mode;

  explicit SeedBaseline(const Calibrationd& cal) : mode(cal.rotationMode()) {
    for (const auto& e : cal.basis().exponents()) powers.push_back({e[0], e[1], e[2]});
    for (int k = 0; k < 6; ++k)
      for (int j = 0; j < cal.basis().size(); ++j) c[k].push_back(cal.coefficients()(j, k));
    center = cal.normalization().center;
    half_extent = cal.normalization().half_extent;
  }

  // x~ = x + sum_j c_xj x^p y^q z^r, each output its own sum, each term std::pow.
  double poly(int k, double x, double y, double z) const {
    double s = 0;
    for (std::size_t j = 0; j < powers.size(); ++j)
      s += c[k][j] * std::pow(x, powers[j][0]) * std::pow(y, powers[j][1]) * std::pow(z, powers[j][2]);
    return s;
  }

  static Eigen::Matrix3d matrix(double a, double b, double g) {
    // The paper's M, written out with its trigonometry.
    Eigen::Matrix3d m;
    m << std::cos(b) * std::cos(a), std::cos(b) * std::sin(a), -std::sin(b),
        std::sin(g) * std::sin(b) * std::cos(a) - std::cos(g) * std::sin(a),
        std::cos(g) * std::cos(a) + std::sin(g) * std::sin(b) * std::sin(a), std::sin(g) * std::cos(b),
        std::sin(g) * std::sin(a) + std::cos(g) * std::sin(b) * std::cos(a),
        std::cos(g) * std::sin(b) * std::sin(a) - std::sin(g) * std::cos(a), std::cos(g) * std::cos(b);
    return m;
  }

  Posed correct(const Posed& in) const {
    const double x = (in.position.x() - center.x()) / half_extent.x();
    const double y = (in.position.y() - center.y()) / half_extent.y();
    const double z = (in.position.z() - center.z()) / half_extent.z();
    Posed out;
    out.position = in.position + Eigen::Vector3d(poly(0, x, y, z), poly(1, x, y, z), poly(2, x, y, z));
    const double r0 = poly(3, x, y, z), r1 = poly(4, x, y, z), r2 = poly(5, x, y, z);
    // Measured angles from the reading, M, M* and M~ = M M*, corrected angles, back to R.
    const Eigen::Matrix3d mm = in.orientation.toRotationMatrix().transpose();
    const double a = std::atan2(mm(0, 1), mm(0, 0)), b = -std::asin(mm(0, 2)), g = std::atan2(mm(1, 2), mm(2, 2));
    Eigen::Matrix3d m_star;
    if (mode == RotationMode::Euler) {
      m_star = matrix(r0, r1, r2);
    } else {
      m_star = Eigen::AngleAxisd(-std::sqrt(r0 * r0 + r1 * r1 + r2 * r2),
                                 Eigen::Vector3d(r0, r1, r2).normalized()).toRotationMatrix();
    }
    const Eigen::Matrix3d mt = matrix(a, b, g) * m_star;
    const double ca = std::atan2(mt(0, 1), mt(0, 0)), cb = -std::asin(mt(0, 2)), cg = std::atan2(mt(1, 2), mt(2, 2));
    out.orientation = Eigen::Quaterniond(matrix(ca, cb, cg).transpose());
    return out;
  }
};

// --- the honest baseline: the seed's equations as a competent user writes them -------------
// Each monomial evaluated once (still std::pow) and used for all six sums; the rotation applied
// the seed's way (measured angles, M, M*, M~ = M M*, corrected angles), as SeedBaseline does.
struct SeedLiteral {
  SeedBaseline base;
  explicit SeedLiteral(const Calibrationd& cal) : base(cal) {}

  Posed correct(const Posed& in) const {
    const auto& b = base;
    const double x = (in.position.x() - b.center.x()) / b.half_extent.x();
    const double y = (in.position.y() - b.center.y()) / b.half_extent.y();
    const double z = (in.position.z() - b.center.z()) / b.half_extent.z();
    double e[6] = {0, 0, 0, 0, 0, 0};
    for (std::size_t j = 0; j < b.powers.size(); ++j) {
      const double m = std::pow(x, b.powers[j][0]) * std::pow(y, b.powers[j][1]) * std::pow(z, b.powers[j][2]);
      for (int k = 0; k < 6; ++k) e[k] += b.c[k][j] * m;
    }
    Posed out;
    out.position = in.position + Eigen::Vector3d(e[0], e[1], e[2]);
    const Eigen::Matrix3d mm = in.orientation.toRotationMatrix().transpose();
    const double a = std::atan2(mm(0, 1), mm(0, 0)), be = -std::asin(mm(0, 2)), g = std::atan2(mm(1, 2), mm(2, 2));
    Eigen::Matrix3d m_star;
    if (b.mode == RotationMode::Euler) {
      m_star = SeedBaseline::matrix(e[3], e[4], e[5]);
    } else {
      const Eigen::Vector3d w(e[3], e[4], e[5]);
      m_star = Eigen::AngleAxisd(-w.norm(), w.normalized()).toRotationMatrix();
    }
    const Eigen::Matrix3d mt = SeedBaseline::matrix(a, be, g) * m_star;
    const double ca = std::atan2(mt(0, 1), mt(0, 0)), cb = -std::asin(mt(0, 2)), cg = std::atan2(mt(1, 2), mt(2, 2));
    out.orientation = Eigen::Quaterniond(SeedBaseline::matrix(ca, cb, cg).transpose());
    return out;
  }
};

// --- shared fixtures ----------------------------------------------------------------------
CalibrationTabled makeTable(long stations, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  CalibrationTabled t;
  t.orientation = OrientationColumns::Quaternion;
  t.stations.resize(std::size_t(stations));
  for (auto& s : t.stations) {
    const Eigen::Vector3d d = drawVector3(u, rng), p(4 * d.x(), 5 + 3 * d.y(), 4 * d.z());
    s.measured.position = p;
    s.true_pose.position = p + 0.1 * Eigen::Vector3d(std::sin(p.x()), std::cos(p.y()), p.z() * p.x() / 16);
    s.measured.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * std::sin(p.z()), Eigen::Vector3d::UnitY()));
  }
  return t;
}

const Calibrationd& calibration(int order, RotationMode mode) {
  static std::map<std::pair<int, int>, Calibrationd> cache;
  auto key = std::make_pair(order, int(mode));
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, fitPolynomial(makeTable(500, 1), {order}, {mode}).calibration).first;
  return it->second;
}

std::vector<Posed> queries(std::size_t n) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Posed> q(n);
  for (auto& p : q) {
    p.position = {4 * u(rng), 5 + 3 * u(rng), 4 * u(rng)};
    const Eigen::Quaterniond r = drawQuaternion(u, rng);
    p.orientation = Eigen::Quaterniond(r.w(), 0.3 * r.x(), 0.3 * r.y(), 0.3 * r.z()).normalized();
  }
  return q;
}

// --- one pose --------------------------------------------------------------------------------
template <typename Scalar>
void BM_Correct(benchmark::State& state) {
  const int order = int(state.range(0));
  const RotationMode mode = RotationMode(state.range(1));
  const Calibration<Scalar> cal = calibration(order, mode).template cast<Scalar>();
  std::vector<Pose<Scalar>> q;
  for (const auto& p : queries(1024)) q.push_back(p.template cast<Scalar>());
  std::size_t i = 0;
  for (auto _ : state) {
    Pose<Scalar> c = cal.correct(q[i++ & 1023]);
    benchmark::DoNotOptimize(c);
  }
}

void BM_CorrectSeedBaseline(benchmark::State& state) {
  const SeedBaseline base(calibration(int(state.range(0)), RotationMode(state.range(1))));
  const auto q = queries(1024);
  std::size_t i = 0;
  for (auto _ : state) {
    Posed c = base.correct(q[i++ & 1023]);
    benchmark::DoNotOptimize(c);
  }
}

void BM_CorrectSeedLiteral(benchmark::State& state) {
  const SeedLiteral base(calibration(int(state.range(0)), RotationMode(state.range(1))));
  const auto q = queries(1024);
  std::size_t i = 0;
  for (auto _ : state) {
    Posed c = base.correct(q[i++ & 1023]);
    benchmark::DoNotOptimize(c);
  }
}

void poseArgs(benchmark::internal::Benchmark* b) {
  for (int order : {3, 5})
    for (RotationMode m : {RotationMode::RotVec, RotationMode::Euler}) b->Args({order, int(m)});
  b->ArgNames({"order", "mode"});
}

BENCHMARK_TEMPLATE(BM_Correct, double)->Apply(poseArgs);
BENCHMARK_TEMPLATE(BM_Correct, float)->Apply(poseArgs);
BENCHMARK(BM_CorrectSeedBaseline)->Apply(poseArgs);
BENCHMARK(BM_CorrectSeedLiteral)->Apply(poseArgs);

// --- the other models (one pose, double, rotvec; fitted to the same 500-station table) -----------
// Each exact and compiled (compile.hpp: a tricubic lattice within 1% of the largest correction;
// these calibrations have no held-out error model, so only that bound applies).
const char* const kModelNames[] = {"grid 6^3",         "rbf r3, 500 centres",     "lookup bump",         "ridge order 5",
                                   "gp, 500 stations", "ensemble poly3+grid+rbf", "rbf r3, 1331 centres"};
constexpr int kModels = 7;

struct ModelCase {
  Calibrationd exact, compiled;
  CompiledDeviation deviation;
  double largest = 0;  ///< largest position correction over the check set
};

const ModelCase& modelCalibration(int which) {
  static std::map<int, ModelCase> cache;
  auto it = cache.find(which);
  if (it == cache.end()) {
    PolynomialSpec ridge{5};
    ridge.basis = BasisType::Legendre;
    ridge.ridge = 1e-4;
    const ModelSpec spec = which == 0                 ? ModelSpec(GridSpec{6})
                           : which == 1 || which == 6 ? ModelSpec(RbfSpec{RbfKernel::Cubic, 1e-3})
                           : which == 2               ? ModelSpec(LookupSpec{LookupWeight::Bump, 0.4})
                           : which == 4               ? ModelSpec(GpSpec{})
                           : which == 5 ? ModelSpec(EnsembleSpec{{PolynomialSpec{3}, GridSpec{6}, RbfSpec{RbfKernel::Cubic, 1e-3}}, {0.4, 0.3, 0.3}})
                                        : ModelSpec(ridge);
    ModelCase c;
    c.exact = fitModel(makeTable(which == 6 ? 1331 : 500, 1), spec, FitOptions{}).calibration;
    const CompileResult<double> r = compileCalibration(c.exact);
    c.compiled = r.calibration;
    c.deviation = r.deviation;
    c.largest = r.deviation.position_tolerance / CompileOptions{}.of_largest;
    it = cache.emplace(which, std::move(c)).first;
  }
  return it->second;
}

void BM_CorrectModel(benchmark::State& state) {
  const ModelCase& m = modelCalibration(int(state.range(0)));
  const Calibrationd& cal = state.range(1) ? m.compiled : m.exact;
  const auto q = queries(1024);
  std::size_t i = 0;
  for (auto _ : state) {
    Posed c = cal.correct(q[i++ & 1023]);
    benchmark::DoNotOptimize(c);
  }
}
BENCHMARK(BM_CorrectModel)->ArgsProduct({benchmark::CreateDenseRange(0, kModels - 1, 1), {0, 1}})->ArgNames({"model", "compiled"});

// --- a tf message through TfCorrector: one transform at a time, or processMessage -----------
// 16 sensors on the order-3 rotvec calibration and 16 other frames per message, as the node
// gets them; batched:1 is what the node does (the sensors as one batch), batched:0 what it did.
void BM_TfMessage(benchmark::State& state) {
  const bool batched = state.range(0) != 0;
  TfCorrector::Config cfg;
  cfg.tracker_frame = "tracker";
  const auto cal = std::make_shared<const Calibrationd>(calibration(3, RotationMode::RotVec));
  std::vector<std::string> names;
  for (int i = 0; i < 16; ++i) {
    names.push_back("sensor_" + std::to_string(i));
    cfg.sensors.push_back({names.back(), "", cal});
  }
  for (int i = 0; i < 16; ++i) names.push_back("robot_link_" + std::to_string(i));
  TfCorrector tc(cfg);
  const std::vector<Posed> q = queries(32);  // the calibration is in metres, as tf
  std::int64_t stamp = 0;
  long corrected = 0;
  for (auto _ : state) {
    stamp += 1000000;
    if (batched) {
      const auto& r = tc.processMessage(
          32, [&](std::size_t k) { return TfCorrector::Header{k < 16 ? std::string_view("tracker") : std::string_view("world"), names[k], stamp}; },
          [&](std::size_t k) { return q[k]; });
      corrected += r[0].outcome == TfCorrector::Outcome::Corrected;
      benchmark::DoNotOptimize(r.data());
    } else {
      for (std::size_t k = 0; k < 32; ++k) {
        const TfCorrector::Result r = tc.process(k < 16 ? "tracker" : "world", names[k], stamp, [&] { return q[k]; });
        corrected += r.outcome == TfCorrector::Outcome::Corrected;
        benchmark::DoNotOptimize(r.pose);
      }
    }
  }
  if (corrected == 0) state.SkipWithError("nothing corrected");
}
BENCHMARK(BM_TfMessage)->Arg(0)->Arg(1)->ArgName("batched");

// --- a batch ---------------------------------------------------------------------------------
template <typename Scalar>
void BM_CorrectBatch(benchmark::State& state) {
  const Calibration<Scalar> cal = calibration(int(state.range(0)), RotationMode(state.range(1))).template cast<Scalar>();
  std::vector<Pose<Scalar>> q;
  for (const auto& p : queries(4096)) q.push_back(p.template cast<Scalar>());
  std::vector<Pose<Scalar>> out(q.size());
  for (auto _ : state) {
    cal.correct(q.data(), out.data(), q.size());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * long(q.size()));
}

template <typename Baseline>
void BM_CorrectBatchBaseline(benchmark::State& state) {
  const Baseline base(calibration(int(state.range(0)), RotationMode(state.range(1))));
  const auto q = queries(4096);
  std::vector<Posed> out(q.size());
  for (auto _ : state) {
    for (std::size_t i = 0; i < q.size(); ++i) out[i] = base.correct(q[i]);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * long(q.size()));
}

BENCHMARK_TEMPLATE(BM_CorrectBatch, double)->Apply(poseArgs);
BENCHMARK_TEMPLATE(BM_CorrectBatch, float)->Apply(poseArgs);
BENCHMARK_TEMPLATE(BM_CorrectBatchBaseline, SeedBaseline)->Apply(poseArgs);
BENCHMARK_TEMPLATE(BM_CorrectBatchBaseline, SeedLiteral)->Apply(poseArgs);

// The batch path's block kernels side by side (order 3, rotvec, 4096 readings): kernel 0 the
// portable SSE2 one, 1 AVX2 + FMA, 2 AVX-512 (skipped where the CPU lacks it), so that the wider
// kernels' gain is a ratio in one process.
template <typename Scalar>
void BM_BatchKernel(benchmark::State& state) {
  using Kernel = void (*)(const detail::PolynomialBatchView<Scalar>&, const Pose<Scalar>*, Pose<Scalar>*, int);
  Kernel kernel = &detail::polynomialBlockDefault<Scalar>;
#if EMTC_AVX2_DISPATCH
  if (state.range(0) == 1 && detail::cpuHasAvx2Fma()) kernel = &detail::polynomialBlockAvx2<Scalar>;
  if (state.range(0) == 2 && detail::cpuHasAvx512()) kernel = &detail::polynomialBlockAvx512<Scalar>;
#endif
  if (state.range(0) > 0 && kernel == &detail::polynomialBlockDefault<Scalar>) {
    state.SkipWithError("this CPU lacks the kernel's instruction set");
    return;
  }
  const Calibration<Scalar> cal = calibration(3, RotationMode::RotVec).template cast<Scalar>();
  const PolynomialBasis basis(3, cal.basis().type());
  const detail::PolynomialBatchView<Scalar> v{cal.coefficients().data(), basis.exponents().data(), basis.size(), 3, cal.basis().type(),
                                              RotationMode::RotVec, cal.normalization().center, cal.normalization().half_extent.cwiseInverse()};
  std::vector<Pose<Scalar>> q;
  for (const auto& p : queries(4096)) q.push_back(p.template cast<Scalar>());
  std::vector<Pose<Scalar>> out(q.size());
  for (auto _ : state) {
    for (std::size_t i = 0; i < q.size(); i += detail::kBatchBlock) kernel(v, q.data() + i, out.data() + i, detail::kBatchBlock);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * long(q.size()));
}
BENCHMARK_TEMPLATE(BM_BatchKernel, double)->ArgName("kernel")->DenseRange(0, 2);
BENCHMARK_TEMPLATE(BM_BatchKernel, float)->ArgName("kernel")->DenseRange(0, 2);

// --- the machine's clock, for the fraction of the arithmetic limit -------------------------
// A chain of dependent integer additions runs at one a cycle on every x86 core.
void BM_ClockCycle(benchmark::State& state) {
  for (auto _ : state) {
    std::uint64_t x = 0;
    for (int i = 0; i < 1000; ++i) {
      x += std::uint64_t(i);
      asm volatile("" : "+r"(x));
    }
    benchmark::DoNotOptimize(x);
  }
  state.SetItemsProcessed(state.iterations() * 1000);
}
BENCHMARK(BM_ClockCycle);

// --- fitting ---------------------------------------------------------------------------------
void BM_Fit(benchmark::State& state) {
  const CalibrationTabled t = makeTable(state.range(0), 3);
  const int order = int(state.range(1));
  for (auto _ : state) {
    FitResult<double> c = fitPolynomial(t, {order}, {RotationMode::RotVec});
    benchmark::DoNotOptimize(c);
  }
  state.counters["stations"] = double(state.range(0));
}
BENCHMARK(BM_Fit)->ArgNames({"stations", "order"})
    ->Args({100, 3})->Args({10000, 3})->Args({1000000, 3})
    ->Args({100, 5})->Args({10000, 5})->Args({1000000, 5})
    ->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(3)->ReportAggregatesOnly(true);

// --- the fits' dense factorisation ------------------------------------------------------------
// The RBF's reduced system (the kernel matrix of the stations projected onto the tail's null
// space) and the Gaussian process's correlation matrix are factorised by InPlaceCholesky; the
// baseline is what a user of Eigen writes: LLT<Ref<MatrixXd>> in place, with its rcond. 1018 is
// the reduced system of a dense 1277-station table's training fold (4/5 of it, less the tail).
Eigen::MatrixXd choleskyCase(long n) {
  std::mt19937 g(1);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd x(n, n + 3);
  for (long i = 0; i < x.size(); ++i) x.data()[i] = normal(g);
  Eigen::MatrixXd a = x * x.transpose() / double(n);
  a.diagonal().array() += 1e-3;
  return a;
}
template <bool Ours>
void BM_Cholesky(benchmark::State& state) {
  const Eigen::MatrixXd a = choleskyCase(state.range(0));
  Eigen::MatrixXd work = a;
  for (auto _ : state) {
    state.PauseTiming();
    work = a;
    state.ResumeTiming();
    double rcond;
    if constexpr (Ours) {
      const InPlaceCholesky c(work);
      rcond = c.rcond();
    } else {
      const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> c(work);
      rcond = c.rcond();
    }
    benchmark::DoNotOptimize(rcond);
  }
}
BENCHMARK_TEMPLATE(BM_Cholesky, false)->Arg(300)->Arg(1018)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Cholesky, true)->Arg(300)->Arg(1018)->Unit(benchmark::kMillisecond);

// The block reflector's largest product in a grid fit's QR, C (m x 480) -= V (m x 32) M (32 x 480)
// at m = 1018 stations, and its transposed one, W (32 x 480) += V^T C: Eigen's (SSE2 without
// -march) against addProduct (packed, AVX2 + FMA or AVX-512 where the CPU has them).
template <bool Ours>
void BM_Product(benchmark::State& state) {
  std::mt19937 g(11);
  std::normal_distribution<double> normal;
  auto random = [&](long r, long c) {
    Eigen::MatrixXd x(r, c);
    for (long i = 0; i < x.size(); ++i) x.data()[i] = normal(g);
    return x;
  };
  const long m = state.range(0);
  const Eigen::MatrixXd v = random(m, 32), mm = random(32, 480);
  Eigen::MatrixXd c = random(m, 480), w = Eigen::MatrixXd::Zero(32, 480);
  for (auto _ : state) {
    if constexpr (Ours) {
      addProduct(w, 1, v, true, c);
      addProduct(c, -1, v, false, mm);
    } else {
      w.noalias() += v.transpose() * c;
      c.noalias() -= v * mm;
    }
    benchmark::DoNotOptimize(c.data());
    benchmark::DoNotOptimize(w.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK_TEMPLATE(BM_Product, false)->Arg(1018)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Product, true)->Arg(1018)->Unit(benchmark::kMicrosecond);

// --- ratio table -----------------------------------------------------------------------------
class RatioReporter : public bench::RecordingReporter {
 public:
  void Finalize() override {
    ConsoleReporter::Finalize();
    // The order-r rotvec correction's arithmetic, per pose: normalisation 6, axis powers 3(r-1),
    // basis 2n, six sums 12n, exp series and quaternion product, normalisation ~70. The limit:
    // the batch kernel's instruction set: AVX-512, 2 FMAs a cycle on 8 doubles = 32 flops (64 in
    // float); AVX2 + FMA, 2 on 4 = 16 (32); SSE2 without FMA: 2 multiplications and 2 additions
    // on 2 = 8 (16).
    const double cycle_ns = std::max(0.0, realNs("BM_ClockCycle") / 1000);
#if EMTC_AVX2_DISPATCH
    const bool avx2 = detail::cpuHasAvx2Fma(), avx512 = detail::cpuHasAvx512();
#else
    const bool avx2 = false, avx512 = false;
#endif
    const double peak_double = avx512 ? 32 : avx2 ? 16 : 8;
    auto flops = [](int order) { return 6 + 3 * (order - 1) + 14 * termCount(order) + 70; };
    // A filtered run (--benchmark_filter) times only some cases: rows and cells without their
    // runs are left out or shown as "-", never as 0 ns and NaN ratios.
    auto nsOf = [&](const std::string& key, double per) {
      const double v = realNs(key);
      return v > 0 ? v / per : -1.0;
    };
    auto cell = [](double v, const char* unit) {
      char buf[32];
      if (v > 0) {
        std::snprintf(buf, sizeof buf, "%8.1f%s", v, unit);
      } else {
        std::snprintf(buf, sizeof buf, "%8s%*s", "-", int(std::strlen(unit)), "");  // as wide as a number and its unit
      }
      return std::string(buf);
    };
    bool header = false;
    for (const char* kind : {"one pose", "batch of 4096 (per pose)"}) {
      for (int order : {3, 5}) {
        for (int mode : {int(RotationMode::RotVec), int(RotationMode::Euler)}) {
          const std::string args = "/order:" + std::to_string(order) + "/mode:" + std::to_string(mode);
          const bool batch = kind[0] == 'b';
          const double per = batch ? 4096 : 1;
          const double d = nsOf((batch ? "BM_CorrectBatch<double>" : "BM_Correct<double>") + args, per);
          if (d <= 0) continue;
          const double f = nsOf((batch ? "BM_CorrectBatch<float>" : "BM_Correct<float>") + args, per);
          const double lit = nsOf((batch ? "BM_CorrectBatchBaseline<SeedLiteral>" : "BM_CorrectSeedLiteral") + args, per);
          const double b = nsOf((batch ? "BM_CorrectBatchBaseline<SeedBaseline>" : "BM_CorrectSeedBaseline") + args, per);
          if (!header) {
            char clock[64] = "not timed (BM_ClockCycle not run)";
            if (cycle_ns > 0) std::snprintf(clock, sizeof clock, "%.2f GHz (dependent additions)", 1 / cycle_ns);
            std::printf("\nemtc against the plain seed-literal baseline (each monomial once, std::pow, the seed's M, M* and\n"
                        "angle extraction) and the term-by-term one (three std::pow a term, each output its own sum);\n"
                        "same process, same calibration, same poses. Clock: %s; batch kernel: %s.\n",
                        clock,
                        avx512 ? "AVX-512" : avx2 ? "AVX2 + FMA" : "SSE2");
            std::printf("%-31s %11s %11s %11s %11s %9s %9s %8s\n", "case", "emtc double", "emtc float", "literal", "term-wise", "x literal",
                        "x termwise", "of limit");
            header = true;
          }
          const std::string name = std::string(batch ? "batch, per pose" : "one pose") + ", order " + std::to_string(order) + ", " +
                                   std::string(toString(RotationMode(mode)));
          char limit[32] = "-";
          if (batch && mode == int(RotationMode::RotVec) && cycle_ns > 0) {
            std::snprintf(limit, sizeof limit, "%.0f%%", 100 * (flops(order) / peak_double * cycle_ns) / d);
          }
          std::printf("%-31s %s %s %s %s %s %s %8s\n", name.c_str(), cell(d, " ns").c_str(), cell(f, " ns").c_str(), cell(lit, " ns").c_str(),
                      cell(b, " ns").c_str(), cell(lit > 0 ? lit / d : -1, "x").c_str(), cell(b > 0 ? b / d : -1, "x").c_str(), limit);
        }
      }
    }
    const double poly3 = nsOf("BM_Correct<double>/order:3/mode:" + std::to_string(int(RotationMode::RotVec)), 1);
    for (int m = 0; m < kModels; ++m) {
      const std::string key = "BM_CorrectModel/model:" + std::to_string(m) + "/compiled:";
      const double exact = realNs(key + "0"), compiled = realNs(key + "1");
      if (exact <= 0 || poly3 <= 0) continue;
      const ModelCase& c = modelCalibration(m);
      std::printf("one pose, %-24s exact %8.1f ns (%6.2fx the order-3 polynomial)", kModelNames[m], exact, exact / poly3);
      if (c.compiled.compiled() && compiled > 0) {
        const auto& cells = c.compiled.compiled()->cells();
        std::printf("; compiled %6.1f ns (%4.2fx), %dx%dx%d cells, deviation %.2g%% of the largest correction, %.3g deg\n", compiled,
                    compiled / poly3, cells[0], cells[1], cells[2], 100 * c.deviation.max_position / c.largest,
                    c.deviation.max_rotation * 180 / M_PI);
      } else {
        std::printf("; %s\n", c.compiled.notCompiled().empty() ? "not compiled (O(1) already)" : c.compiled.notCompiled().c_str());
      }
    }
    const double one = realNs("BM_TfMessage/batched:0"), batch = realNs("BM_TfMessage/batched:1");
    if (one > 0 && batch > 0) {
      std::printf("a message of 16 sensors (order 3, rotvec) and 16 other frames through TfCorrector: transform by transform %.0f ns, "
                  "processMessage (the node's path) %.0f ns, %.2fx\n", one, batch, one / batch);
    }
    for (long n : {300L, 1018L}) {
      auto timeOf = [&](const std::string& key) {  // a single run, or the median of repetitions
        const double v = realNs(key);
        return v > 0 ? v : realNs(key + "_median");
      };
      const double eigen = timeOf("BM_Cholesky<false>/" + std::to_string(n)), ours = timeOf("BM_Cholesky<true>/" + std::to_string(n));
      if (eigen > 0 && ours > 0) {
        std::printf("Cholesky with rcond, n %4ld: Eigen's LLT %7.2f ms, InPlaceCholesky (%s) %7.2f ms, %.2fx\n", n, eigen / 1e6,
                    avx512 ? "AVX-512" : avx2 ? "AVX2 + FMA" : "Eigen's LLT", ours / 1e6, eigen / ours);
      }
    }
    for (const char* scalar : {"double", "float"}) {
      const std::string k = std::string("BM_BatchKernel<") + scalar + ">/kernel:";
      auto timeOf = [&](const std::string& key) {  // the median of repetitions, or a single run
        const double median = realNs(key + "_median");
        return median > 0 ? median : realNs(key);
      };
      const double sse2 = timeOf(k + "0"), avx2_ns = timeOf(k + "1"), avx512_ns = timeOf(k + "2");
      if (sse2 > 0 && avx2_ns > 0) {
        std::printf("batch kernels, %s, order 3, rotvec, per pose: SSE2 %.2f ns, AVX2 + FMA %.2f ns (%.2fx)", scalar, sse2 / 4096, avx2_ns / 4096,
                    sse2 / avx2_ns);
        if (avx512_ns > 0) std::printf(", AVX-512 %.2f ns (%.2fx SSE2, %.2fx AVX2)", avx512_ns / 4096, sse2 / avx512_ns, avx2_ns / avx512_ns);
        std::printf("\n");
      }
    }
    {
      auto timeOf = [&](const std::string& key) {  // the median of repetitions, or a single run
        const double median = realNs(key + "_median");
        return median > 0 ? median : realNs(key);
      };
      const double eigen = timeOf("BM_Product<false>/1018"), ours = timeOf("BM_Product<true>/1018");
      if (eigen > 0 && ours > 0) {
        std::printf("block reflector products (1018 x 32 by 32 x 480, both ways): Eigen's %.0f us, addProduct (%s) %.0f us, %.2fx\n", eigen / 1e3,
                    avx512 ? "AVX-512" : avx2 ? "AVX2 + FMA" : "Eigen's", ours / 1e3, eigen / ours);
      }
    }
    for (int order : {3, 5}) {
      for (long n : {100L, 10000L, 1000000L}) {
        const std::string key = "BM_Fit/stations:" + std::to_string(n) + "/order:" + std::to_string(order) +
                                "/iterations:1/repeats:3_median";
        const double fit = realNs(key);
        if (fit > 0) std::printf("fit, order %d, %8ld stations: %10.3f ms (median of 3)\n", order, n, fit / 1e6);
      }
    }
  }
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
