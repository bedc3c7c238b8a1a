// Fuzzes the robot model check (urdfdom underneath): any text either checks (frames returned)
// or throws InputError naming the source; it never crashes or throws anything else.
#include <console_bridge/console.h>

#include "emtc/ros/robot_model_check.h"
#include "fuzz_support.hpp"

// urdfdom reports every parse error on stderr through console_bridge: 1.3 GB of log in a
// 40-minute run, and most of its time spent printing. The harness checks the InputError instead.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size) {
  const std::string xml(reinterpret_cast<const char*>(data), size);
  try {
    (void)emtc::checkOutputFramesAgainstUrdf(xml, "fuzz.urdf", {"sensor_1", "hand", "base_link"}, "tracker");
  } catch (const emtc::InputError& e) {
    emtc::fuzz::checkNamesWhere(e, "fuzz.urdf", "");
  }
  try {
    (void)emtc::fixedTransformFromUrdf(xml, "fuzz.urdf", "world", "tracker");
  } catch (const emtc::InputError& e) {
    emtc::fuzz::checkNamesWhere(e, "fuzz.urdf", "");
  }
  return 0;
}
