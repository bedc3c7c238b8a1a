// Fuzzes the pose stream reader (emtc_pair's CSV and NDI exports): a stream either parses, in
// time order with finite values and unit quaternions, or throws InputError naming the file.
#include <sstream>

#include "emtc/reference/pose_stream.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::istringstream in(text);
  try {
    const emtc::PoseStream s = emtc::parsePoseStream(in, "fuzz_stream.csv");
    double last = -INFINITY;
    for (const auto& p : s.samples) {
      EMTC_FUZZ_CHECK(std::isfinite(p.t) && p.t >= last, "samples are in time order with finite stamps");
      last = p.t;
      EMTC_FUZZ_CHECK(p.pose.position.allFinite() && p.pose.orientation.coeffs().allFinite(), "samples are finite");
      EMTC_FUZZ_CHECK(std::abs(p.pose.orientation.norm() - 1) <= 1e-3, "unit quaternions");
    }
  } catch (const emtc::InputError& e) {
    emtc::fuzz::checkNamesWhere(e, "fuzz_stream.csv", "");
  }
  return 0;
}
