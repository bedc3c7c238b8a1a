// Fuzzes TfCorrector::process, the node's every decision, with random transforms (any bit
// pattern for stamps and poses: NaN, inf, denormals, 1e300, zero and non-unit quaternions; any
// frame names) against a random valid polynomial calibration, policy and calibration frame: a
// configured sensor's output is always finite with a unit quaternion, and every reading is
// counted once. The same transforms as messages (runs of one clock value) through
// processMessage, the node's path, give the same decisions and the same poses (to 1e-9: a
// logic error is off by far more, and a calibration of any coefficients near its box may cancel
// terms) while every reading lies within 10 half extents of the box (further out, rounding may
// tip one path into overflow and not the other).
#include <cmath>
#include <vector>

#include "emtc/stream/tf_corrector.hpp"
#include "fuzz_support.hpp"

namespace {

double bounded(emtc::fuzz::Bytes& b, double scale) {
  const double u = double(b.take<std::uint16_t>()) / 65535.0;  // [0, 1]
  return scale * (2 * u - 1);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size) {
  using namespace emtc;
  fuzz::Bytes b(data, size);
  // A valid calibration: order 0-4, coefficients up to 1 unit / 0.5 rad, a box of 0.1-10 units.
  const int order = b.take<std::uint8_t>() % 5;
  const RotationMode rotation = RotationMode(b.take<std::uint8_t>() % 3);
  const LengthUnit unit = b.take<std::uint8_t>() % 2 ? LengthUnit::Foot : LengthUnit::Metre;
  BoxNormalization<double> box;
  for (int k = 0; k < 3; ++k) {
    box.center[k] = bounded(b, 5);
    box.half_extent[k] = 0.1 + std::abs(bounded(b, 5));
  }
  const PolynomialBasis basis(order);
  Calibrationd::Coefficients c(basis.size(), 6);
  for (int i = 0; i < c.rows(); ++i)
    for (int j = 0; j < 6; ++j) c(i, j) = bounded(b, j < 3 ? 1.0 : 0.5) / double(c.rows());
  TfCorrector::Config cfg;
  cfg.tracker_frame = "tracker";
  const auto cal = std::make_shared<const Calibrationd>(Calibrationd::polynomial(order, rotation, unit, box, c));
  cfg.sensors = {{"s1", "", cal}, {"s2", "hand", cal}};
  cfg.out_of_volume = OutOfVolume(b.take<std::uint8_t>() % 4);
  if (b.take<std::uint8_t>() % 2) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(bounded(b, 3), Eigen::Vector3d(1, 2, 3).normalized()));
    cfg.calibration_from_tracker = Posed(q, Eigen::Vector3d(bounded(b, 10), bounded(b, 10), bounded(b, 10)));
  }
  TfCorrector tc(cfg), batched(cfg);
  struct Reading {
    std::string_view parent, child;
    std::int64_t stamp, now;
    Posed pose;
    TfCorrector::Result r;
  };
  std::vector<Reading> readings;
  static const char* names[] = {"s1", "s2", "hand", "tracker", "base_link", "", "s1 ", "S1"};
  long sensor_readings[2] = {0, 0};
  while (!b.empty()) {
    const std::uint8_t pick = b.take<std::uint8_t>();
    const std::string_view child = names[pick % 8];
    const std::string_view parent = (pick >> 3) % 4 ? "tracker" : names[(pick >> 5) % 8];
    const std::int64_t stamp = (pick & 0x80) ? b.take<std::int64_t>() : std::int64_t(b.take<std::uint16_t>()) * 1000000;
    const std::int64_t now = b.take<std::uint8_t>() % 2 ? std::int64_t(b.take<std::uint16_t>()) * 1000000 : 0;
    Posed p;
    const std::uint8_t how = b.take<std::uint8_t>();
    for (int k = 0; k < 3; ++k) p.position[k] = how % 2 ? b.take<double>() : bounded(b, 20);
    if ((how >> 1) % 2) {
      p.orientation.coeffs() = Eigen::Vector4d(b.take<double>(), b.take<double>(), b.take<double>(), b.take<double>());
    } else {
      p.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(bounded(b, 3.2), Eigen::Vector3d(bounded(b, 1), 1, bounded(b, 1)).normalized()));
    }
    const TfCorrector::Result r = tc.process(parent, child, stamp, p, now);
    readings.push_back({parent, child, stamp, now, p, r});
    if (r.sensor != TfCorrector::npos) ++sensor_readings[r.sensor];
    if (r.outcome == TfCorrector::Outcome::Corrected) {
      EMTC_FUZZ_CHECK(r.sensor != TfCorrector::npos, "only configured sensors are corrected");
      EMTC_FUZZ_CHECK(r.pose.position.allFinite(), "a corrected position is finite");
      EMTC_FUZZ_CHECK(r.pose.orientation.coeffs().allFinite() && std::abs(r.pose.orientation.norm() - 1) < 1e-9,
                      "a corrected orientation is a unit quaternion");
      EMTC_FUZZ_CHECK(r.child == tc.config().sensors[r.sensor].output_frame, "published under the output frame");
    }
  }
  // As the node sees them: messages of consecutive readings under one clock value.
  bool moderate = true;
  for (std::size_t first = 0; first < readings.size();) {
    std::size_t end = first + 1;
    while (end < readings.size() && readings[end].now == readings[first].now) ++end;
    const auto& got = batched.processMessage(
        end - first,
        [&](std::size_t k) { return TfCorrector::Header{readings[first + k].parent, readings[first + k].child, readings[first + k].stamp}; },
        [&](std::size_t k) { return readings[first + k].pose; }, readings[first].now);
    for (std::size_t k = 0; k < end - first; ++k) {
      const Reading& x = readings[first + k];
      // (The reading in the calibration's frame and unit, normalised to its box.)
      Eigen::Vector3d in_cal = x.pose.position;
      if (cfg.calibration_from_tracker) in_cal = cfg.calibration_from_tracker->orientation * in_cal + cfg.calibration_from_tracker->position;
      in_cal /= metresPer(unit);
      moderate = moderate && in_cal.allFinite() && ((in_cal - box.center).cwiseQuotient(box.half_extent)).cwiseAbs().maxCoeff() < 10;
      if (!moderate) break;  // from here on rounding may tip one path into overflow and not the other
      EMTC_FUZZ_CHECK(got[k].outcome == x.r.outcome && got[k].sensor == x.r.sensor && got[k].child == x.r.child,
                      "processMessage decides as process");
      if (x.r.outcome == TfCorrector::Outcome::Corrected) {
        EMTC_FUZZ_CHECK((got[k].pose.position - x.r.pose.position).norm() <= 1e-9 * (1 + x.r.pose.position.norm()) &&
                            got[k].pose.orientation.angularDistance(x.r.pose.orientation) <= 1e-9,
                        "processMessage corrects as process");
      }
    }
    if (!moderate) break;
    first = end;
  }
  for (std::size_t i = 0; i < 2; ++i) {
    const SensorCounters& k = tc.counters()[i];
    EMTC_FUZZ_CHECK(k.received == sensor_readings[i], "every reading is counted");
    EMTC_FUZZ_CHECK(k.published + k.dropped_invalid + k.dropped_stale + k.dropped_future + k.wrong_parent + k.dropped_out_of_volume == k.received,
                    "every reading is published or dropped for a counted reason");
  }
  return 0;
}
