// emtc: the clock offset between an EM stream and a reference stream whose clocks are unrelated
// (independent device clocks, stamps on arrival: origins minutes apart, latencies of tens of
// milliseconds).
//
// Coarse: the two sensors are rigidly joined, so their angular speeds |w(t)| are the same
// signal whatever X and Y are, and their linear speeds |v(t)| are the same up to the lever
// arm's w x r (exactly when the orientation is held: a robot that keeps the tool's
// orientation, whose angular speeds are noise alone). Both speeds are resampled on one grid (a
// 50 ms central difference of the slerped pose, so that EM noise does not dominate), and each
// one's normalised cross-correlation is computed over every lag with at least `min_overlap`
// seconds of common data, by FFT (so the whole plausible range costs O(n log n)); per speed the
// lag chosen is the one whose correlation is the strongest evidence of a relation (Fisher's z
// times the root of the common samples), so that a lag sharing a few seconds does not win by the
// noise of a short correlation; the angular speeds' lag where both place the clocks alike, else
// the speed that agrees better (the larger correlation at its lag). Fine: the offset that minimises that speed's mismatch at the EM
// stamps, the vertex of a parabola fitted to it within two grid steps of the coarse peak (see
// angularSpeedMismatch for why not the hand-eye residual).
#pragma once

#include <unsupported/Eigen/FFT>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>
#include <vector>

#include "emtc/detail/compiled.hpp"
#include "emtc/reference/pose_stream.hpp"

namespace emtc {

struct TimeAlignmentOptions {
  double grid = 0.01;          ///< s, resampling step of the coarse search
  double speed_window = 0.05;  ///< s, central difference of the angular speed
  double max_gap = 0.05;       ///< s, no interpolation across longer gaps
  double min_overlap = 10;     ///< s, least common data a lag needs (less: the shorter stream's half)
};

/// The speed whose correlation placed the offset.
enum class AlignmentSignal { AngularSpeed, LinearSpeed };

inline const char* toString(AlignmentSignal s) { return s == AlignmentSignal::AngularSpeed ? "angular-speed" : "linear-speed"; }

struct TimeAlignment {
  double offset = 0;       ///< s added to the reference stamps to put them on the EM clock
  double correlation = 0;  ///< of the chosen speeds at the coarse peak
  AlignmentSignal signal = AlignmentSignal::AngularSpeed;  ///< the speed chosen
  /// Each speed's correlation at its own coarse peak (NaN: no lag left enough common data).
  double angular_correlation = std::numeric_limits<double>::quiet_NaN(), linear_correlation = std::numeric_limits<double>::quiet_NaN();
  double coarse = 0;       ///< the coarse estimate (s)
  double residual = std::numeric_limits<double>::quiet_NaN();  ///< RMS angular-speed mismatch at the offset (rad/s)
  double overlap = 0;      ///< s of common data at the offset
};

/// Mean squared difference of the two streams' angular speeds at the EM stamps (the reference's
/// at stamp - offset), over the EM samples where both are defined; NaN when fewer than 100 are.
/// The fine criterion: unlike a hand-eye residual, it does not see the static distortion, which
/// in a distorted room is tens of times what a few milliseconds of offset add.
EMTC_COMPILED_INLINE double angularSpeedMismatch(const PoseStream& em, const PoseStream& ref, double offset, const TimeAlignmentOptions& o);

/// The linear speeds' mismatch at the EM stamps (the reference's at stamp - offset): one minus
/// the squared uncentred correlation of |v_em| and |v_ref|, so that neither the streams' length
/// units nor the distortion's local scale enter; NaN when fewer than 100 samples have both.
EMTC_COMPILED_INLINE double linearSpeedMismatch(const PoseStream& em, const PoseStream& ref, double offset, const TimeAlignmentOptions& o);

/// Estimates the offset (see the file comment). Throws InputError when no lag leaves enough
/// common data.
EMTC_COMPILED_INLINE TimeAlignment estimateTimeOffset(const PoseStream& em, const PoseStream& ref, const TimeAlignmentOptions& o = {});

// The definitions (and their helpers): here header-only, in src/fitting/reference.cpp under
// EMTC_FITTING_COMPILED (emtc/detail/compiled.hpp).
#if !defined(EMTC_FITTING_COMPILED) || defined(EMTC_DEFINE_REFERENCE)

namespace time_detail {

/// The speed between two poses 2h apart, times 2h: the rotation angle, or the distance.
inline double travelled(const Posed& a, const Posed& b, AlignmentSignal signal) {
  return signal == AlignmentSignal::AngularSpeed ? rotationAngle(a.orientation, b.orientation) : (b.position - a.position).norm();
}

/// |w| or |v| on the grid t0 + k dt (rad/s, length units/s; NaN where the stream has no data or
/// a gap).
inline std::vector<double> speedOnGrid(const PoseStream& s, double t0, double dt, std::size_t n, const TimeAlignmentOptions& o,
                                       AlignmentSignal signal) {
  std::vector<double> w(n, std::numeric_limits<double>::quiet_NaN());
  const double h = o.speed_window / 2;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = t0 + double(k) * dt;
    const auto a = s.at(t - h, o.max_gap), b = s.at(t + h, o.max_gap);
    if (a && b) w[k] = travelled(*a, *b, signal) / (2 * h);
  }
  return w;
}

/// f(em speed, reference speed) at the EM stamps (every one, or evenly spread 20,000 of them),
/// the reference's at stamp - offset, where both are defined; returns how many.
template <typename F>
long forEachSpeedPair(const PoseStream& em, const PoseStream& ref, double offset, const TimeAlignmentOptions& o, AlignmentSignal signal, F&& f) {
  const double h = o.speed_window / 2;
  long count = 0;
  const std::size_t n = em.samples.size();
  const std::size_t step = std::max<std::size_t>(1, n / 20000);
  for (std::size_t i = 0; i < n; i += step) {
    const double t = em.samples[i].t;
    const auto a = em.at(t - h, o.max_gap), b = em.at(t + h, o.max_gap);
    const auto c = ref.at(t - offset - h, o.max_gap), d = ref.at(t - offset + h, o.max_gap);
    if (!a || !b || !c || !d) continue;
    f(travelled(*a, *b, signal) / (2 * h), travelled(*c, *d, signal) / (2 * h));
    ++count;
  }
  return count;
}

inline std::size_t fftSize(std::size_t n) {
  std::size_t m = 1;
  while (m < n) m <<= 1;
  return m;
}

/// c[k] = sum_i a[i] b[i - k] for lags k = -(nb-1) .. na-1, returned at index k + nb - 1.
inline std::vector<double> crossCorrelate(const std::vector<double>& a, const std::vector<double>& b) {
  const std::size_t n = fftSize(a.size() + b.size());
  Eigen::FFT<double> fft;
  std::vector<double> pa(n, 0.0), pb(n, 0.0);
  std::copy(a.begin(), a.end(), pa.begin());
  std::copy(b.begin(), b.end(), pb.begin());
  std::vector<std::complex<double>> fa, fb;
  fft.fwd(fa, pa);
  fft.fwd(fb, pb);
  for (std::size_t i = 0; i < fa.size(); ++i) fa[i] *= std::conj(fb[i]);
  std::vector<double> c;
  fft.inv(c, fa);
  // Circular result: lag k >= 0 at c[k], lag k < 0 at c[n + k].
  std::vector<double> out(a.size() + b.size() - 1);
  for (long k = -long(b.size()) + 1; k < long(a.size()); ++k) out[std::size_t(k + long(b.size()) - 1)] = c[std::size_t(k >= 0 ? k : long(n) + k)];
  return out;
}

/// The coarse search over one speed: Pearson's r at every lag whose common samples are at least
/// `need`, and the lag of the strongest evidence (best < 0: none).
struct LagPeak {
  long best = -1;
  double r_best = -2;
  std::vector<double> r, count;  ///< per lag index (r -2: not judged)
};

inline LagPeak lagPeak(std::vector<double> we, std::vector<double> wr, double need) {
  // Pearson correlation per lag from masked sums (each stream standardised over its data).
  auto standardise = [](std::vector<double>& w, std::vector<double>& mask) {
    double s = 0, s2 = 0, c = 0;
    for (double v : w)
      if (std::isfinite(v)) s += v, s2 += v * v, ++c;
    const double mean = c > 0 ? s / c : 0, sd = c > 1 ? std::sqrt(std::max(1e-300, s2 / c - mean * mean)) : 1;
    mask.assign(w.size(), 0.0);
    for (std::size_t i = 0; i < w.size(); ++i) {
      if (std::isfinite(w[i])) w[i] = (w[i] - mean) / sd, mask[i] = 1;
      else w[i] = 0;
    }
  };
  std::vector<double> me, mr;
  standardise(we, me);
  standardise(wr, mr);
  std::vector<double> we2(we.size()), wr2(wr.size());
  for (std::size_t i = 0; i < we.size(); ++i) we2[i] = we[i] * we[i];
  for (std::size_t i = 0; i < wr.size(); ++i) wr2[i] = wr[i] * wr[i];
  const std::vector<double> sxy = crossCorrelate(we, wr), sx = crossCorrelate(we, mr), sy = crossCorrelate(me, wr),
                            sxx = crossCorrelate(we2, mr), syy = crossCorrelate(me, wr2);
  LagPeak p;
  p.count = crossCorrelate(me, mr);
  // The lag with the most evidence against no relation, not the largest correlation: Fisher's
  // z = atanh(r) times sqrt(n - 3), n the common grid samples. The largest correlation of lags
  // that share little data is a noisy one: near metal the EM orientation turns as the sensor
  // moves, the angular speeds agree less at the true lag, and on 300 s of work by a steel cart a
  // lag sharing 26 s beat it (TheOffsetOfAWalkByMetalIsNotALagOfLittleOverlap). (The grid's
  // samples are correlated over the motions' seconds, so the score is not a calibrated
  // significance; but lags that share nearly all of two streams, the true one's case, are
  // ordered by r alone, as before. On the live self-calibration's metal walk the old criterion
  // kept lags 75-82 s off sharing 13-16 s at r 0.57-0.82; this one the true lag at 0.45-0.50.)
  double best_z = -std::numeric_limits<double>::infinity();
  p.r.assign(sxy.size(), -2);
  for (std::size_t k = 0; k < sxy.size(); ++k) {
    const double n = std::round(p.count[k]);
    if (n < need || n < 10) continue;
    const double cov = sxy[k] - sx[k] * sy[k] / n, vx = sxx[k] - sx[k] * sx[k] / n, vy = syy[k] - sy[k] * sy[k] / n;
    if (!(vx > 0 && vy > 0)) continue;
    p.r[k] = cov / std::sqrt(vx * vy);
    const double z = std::atanh(std::clamp(p.r[k], -1 + 1e-12, 1 - 1e-12)) * std::sqrt(n - 3);
    if (z > best_z) best_z = z, p.r_best = p.r[k], p.best = long(k);
  }
  return p;
}

}  // namespace time_detail

EMTC_COMPILED_INLINE double angularSpeedMismatch(const PoseStream& em, const PoseStream& ref, double offset, const TimeAlignmentOptions& o) {
  double sum = 0;
  const long count = time_detail::forEachSpeedPair(em, ref, offset, o, AlignmentSignal::AngularSpeed, [&](double a, double b) { sum += (a - b) * (a - b); });
  return count >= 100 ? sum / double(count) : std::numeric_limits<double>::quiet_NaN();
}

EMTC_COMPILED_INLINE double linearSpeedMismatch(const PoseStream& em, const PoseStream& ref, double offset, const TimeAlignmentOptions& o) {
  double sab = 0, saa = 0, sbb = 0;
  const long count = time_detail::forEachSpeedPair(em, ref, offset, o, AlignmentSignal::LinearSpeed, [&](double a, double b) {
    sab += a * b, saa += a * a, sbb += b * b;
  });
  if (count < 100 || !(saa > 0 && sbb > 0)) return std::numeric_limits<double>::quiet_NaN();
  return 1 - sab * sab / (saa * sbb);
}

EMTC_COMPILED_INLINE TimeAlignment estimateTimeOffset(const PoseStream& em, const PoseStream& ref, const TimeAlignmentOptions& o) {
  using namespace time_detail;
  const double dt = o.grid;
  const std::size_t ne = std::size_t(std::floor((em.end() - em.start()) / dt)) + 1;
  const std::size_t nr = std::size_t(std::floor((ref.end() - ref.start()) / dt)) + 1;
  const double shorter = std::min(em.end() - em.start(), ref.end() - ref.start());
  const double need = std::min(o.min_overlap, 0.5 * shorter) / dt;
  auto peakOf = [&](AlignmentSignal signal) {
    return lagPeak(speedOnGrid(em, em.start(), dt, ne, o, signal), speedOnGrid(ref, ref.start(), dt, nr, o, signal), need);
  };
  const LagPeak angular = peakOf(AlignmentSignal::AngularSpeed), linear = peakOf(AlignmentSignal::LinearSpeed);
  // The angular speeds where both speeds place the clocks alike (within the fine search's two
  // grid steps): they are exact whatever the lever arm and the distortion's local scale, which
  // the linear speeds carry (w x r; near metal |J v| weights one end of a move more than the
  // other: on 300 s by the demo's cart the linear peak was 9.3 ms off at r 0.87, the angular one
  // 2.9 ms at a lower r). Elsewhere the speed that agrees better: a held orientation leaves the
  // angular speeds noise, whose best lag is anywhere.
  const bool agree = angular.best >= 0 && linear.best >= 0 && std::abs(angular.best - linear.best) <= 2;
  const bool use_linear = linear.best >= 0 && (angular.best < 0 || (!agree && linear.r_best > angular.r_best));
  const LagPeak& peak = use_linear ? linear : angular;
  const long best = peak.best;
  const std::vector<double>& r = peak.r;
  if (best < 0) {
    throw InputError(em.source + " and " + ref.source + ": the streams share less than " + io::formatFixed(need * dt, 1) +
                     " s of data at any time offset (EM " + io::formatFixed(em.end() - em.start(), 1) + " s, reference " +
                     io::formatFixed(ref.end() - ref.start(), 1) + " s long)");
  }
  // Parabolic peak between the grid steps.
  double frac = 0;
  if (best > 0 && best + 1 < long(r.size()) && r[std::size_t(best - 1)] > -2 && r[std::size_t(best + 1)] > -2) {
    const double a = r[std::size_t(best - 1)], b = r[std::size_t(best)], c = r[std::size_t(best + 1)];
    const double den = a - 2 * b + c;
    if (den < 0) frac = std::clamp(0.5 * (a - c) / den, -0.5, 0.5);
  }
  // Lag k (index minus nr - 1): EM grid i matches reference grid i - k, so
  // em.start + i dt = ref.start + (i - k) dt + offset.
  TimeAlignment out;
  out.correlation = peak.r_best;
  out.signal = use_linear ? AlignmentSignal::LinearSpeed : AlignmentSignal::AngularSpeed;
  if (angular.best >= 0) out.angular_correlation = angular.r_best;
  if (linear.best >= 0) out.linear_correlation = linear.r_best;
  out.coarse = em.start() - ref.start() + (double(best - long(nr) + 1) + frac) * dt;
  out.overlap = peak.count[std::size_t(best)] * dt;
  auto mismatch = [&](double offset) { return use_linear ? linearSpeedMismatch(em, ref, offset, o) : angularSpeedMismatch(em, ref, offset, o); };
  // Fine: the vertex of a least-squares parabola through the mismatch at 21 offsets within two
  // grid steps of the coarse peak (the mismatch has a noise floor a few milliseconds wide, on
  // which a minimiser wanders; the parabola's flanks place the vertex to a fraction of that).
  const double span = 2 * dt;
  Eigen::MatrixXd design(21, 3);
  Eigen::VectorXd value(21);
  int rows = 0;
  for (int k = 0; k < 21; ++k) {
    const double d = span * (double(k) - 10) / 10;
    const double f = mismatch(out.coarse + d);
    if (!std::isfinite(f)) continue;
    design.row(rows) << 1.0, d / span, (d / span) * (d / span);
    value[rows++] = f;
  }
  out.offset = out.coarse;
  if (rows >= 5) {
    const Eigen::Vector3d c = design.topRows(rows).colPivHouseholderQr().solve(value.head(rows));
    if (c[2] > 0) out.offset = out.coarse + std::clamp(-c[1] / (2 * c[2]), -1.0, 1.0) * span;
  }
  out.residual = std::sqrt(angularSpeedMismatch(em, ref, out.offset, o));
  return out;
}
#endif  // definitions

}  // namespace emtc
