// Fuzzes the calibration reader over every model and section: a file either reads, and then its
// calibration corrects finite readings (inside the volume, at its corners, far outside, under
// clamp) to finite poses with unit quaternions, or it throws InputError naming the file and a key.
#include <cmath>

#include "emtc/io/calibration_yaml.hpp"
#include "fuzz_support.hpp"

namespace {

void checkCorrects(const emtc::Calibrationd& cal) {
  const auto& box = cal.volume().box;
  if (box.isEmpty() || !box.min().allFinite() || !box.max().allFinite()) return;
  std::vector<Eigen::Vector3d> at = {box.center(), box.min(), box.max(), cal.volume().hull_center, {1e300, -1e300, 0}, {0, 0, 1e30}};
  for (int k = 0; k < 8; ++k) at.push_back(box.corner(Eigen::AlignedBox3d::CornerType(k)));
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  for (const Eigen::Vector3d& p : at) {
    if (!p.allFinite()) continue;
    const emtc::Correction<double> c = cal.correct(emtc::Posed(q, p), emtc::OutOfVolume::Clamp);
    EMTC_FUZZ_CHECK(c.kept, "clamp keeps every reading");
    EMTC_FUZZ_CHECK(c.pose.position.allFinite(), "a finite reading is corrected to a finite position");
    EMTC_FUZZ_CHECK(c.pose.orientation.coeffs().allFinite() && std::abs(c.pose.orientation.norm() - 1) < 1e-6,
                    "a finite reading is corrected to a unit quaternion");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    checkCorrects(emtc::io::calibrationFromYaml(text, "fuzz.yaml"));
  } catch (const emtc::InputError& e) {
    emtc::fuzz::checkNamesWhere(e, "fuzz.yaml", "");
  }
  return 0;
}
