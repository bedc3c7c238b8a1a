// tf_remapper_cpp-style frame mappings and the static transforms a republisher keeps.
#include <gtest/gtest.h>

#include "emtc/stream/frame_mappings.hpp"

using namespace emtc;
using Mappings = std::vector<FrameMappings::Mapping>;

TEST(FrameMappings, RenamesDeletesAndLeavesTheRest) {
  const FrameMappings m(Mappings{{"camera", "optical_camera"}, {"old_base", "base"}, {"debug", ""}});
  EXPECT_EQ(m.map("camera"), "optical_camera");
  EXPECT_EQ(m.map("other"), "other");
  EXPECT_EQ(m.map("debug"), "");
  auto a = m.apply("old_base", "camera");  // parent and child both renamed
  EXPECT_EQ(a.action, FrameMappings::Action::Renamed);
  EXPECT_EQ(a.parent, "base");
  EXPECT_EQ(a.child, "optical_camera");
  EXPECT_EQ(m.apply("world", "tool").action, FrameMappings::Action::Unchanged);
  EXPECT_EQ(m.apply("debug", "tool").action, FrameMappings::Action::Deleted);  // a deleted parent takes its children's transforms
  EXPECT_EQ(m.apply("world", "debug").action, FrameMappings::Action::Deleted);
  try {
    FrameMappings(Mappings{{"a", "b"}, {"a", "c"}});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "parameter '~mappings[1]': frame 'a' is mapped twice");
  }
  EXPECT_THROW(FrameMappings(Mappings{{"", "b"}}), InputError);
}

TEST(StaticTransforms, KeepsOneMappedTransformPerChildAndSaysWhenSomethingChanged) {
  StaticTransforms s(FrameMappings(Mappings{{"cam", "camera"}, {"junk", ""}}));
  FrameTransform t{"world", "cam", 5, Posed()};
  EXPECT_TRUE(s.add(t));
  EXPECT_FALSE(s.add(t));  // the same again: nothing to republish
  EXPECT_FALSE(s.add({"world", "junk", 5, Posed()}));
  t.pose.position.x() = 1;
  EXPECT_TRUE(s.add(t));  // moved: republish
  EXPECT_TRUE(s.add({"world", "base", 5, Posed()}));
  const std::vector<FrameTransform> all = s.all();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].child, "base");
  EXPECT_EQ(all[1].child, "camera");
  EXPECT_EQ(all[1].pose.position.x(), 1);
}
