// emtc ROS layer: one tf2_msgs/TFMessage through a TfCorrector and the frame mappings, as the
// correction node publishes it and emtc_correct_bag writes it (the same function, so the two agree).
#pragma once

#include <boost/make_shared.hpp>
#include <tf2_msgs/TFMessage.h>

#include <cstdint>

#include "emtc/ros/msg_conversions.h"
#include "emtc/stream/frame_mappings.hpp"
#include "emtc/stream/tf_corrector.hpp"

namespace emtc {

/// ros::Time as integer nanoseconds (exact, unlike seconds as a double).
inline std::int64_t stampNs(const ros::Time& t) { return std::int64_t(t.toNSec()); }

/// The message to publish for `msg`: `msg` itself while every transform passes through unchanged
/// (no copy of its frame names; zero-copy between nodelets), otherwise a new message with the
/// sensor frames corrected, the other frames mapped (renamed or deleted) and the dropped ones left
/// out (it may then be empty). `on_result(transform, result)` is called for every transform of a
/// configured sensor (e.g. for warnings and counts). `now_ns`: the clock for the future-stamp
/// check (ros::Time::now(), a bag's record time), 0 for none.
template <typename OnResult>
tf2_msgs::TFMessage::ConstPtr correctTfMessage(TfCorrector& corrector, const FrameMappings& mappings,
                                               const tf2_msgs::TFMessage::ConstPtr& msg, OnResult&& on_result, std::int64_t now_ns = 0) {
  tf2_msgs::TFMessage::Ptr out;
  const auto& in = msg->transforms;
  // The message's sensors at once (those sharing a calibration as one batch), then each
  // transform's result in order.
  const std::vector<TfCorrector::Result>& results = corrector.processMessage(
      in.size(),
      [&](std::size_t k) {
        return TfCorrector::Header{in[k].header.frame_id, in[k].child_frame_id, stampNs(in[k].header.stamp)};
      },
      [&](std::size_t k) { return poseFromMsg(in[k].transform); }, now_ns);
  for (std::size_t k = 0; k < in.size(); ++k) {
    const geometry_msgs::TransformStamped& t = in[k];
    const TfCorrector::Result& r = results[k];
    if (r.sensor != TfCorrector::npos) on_result(t, r);
    FrameMappings::Mapped mapped;
    if (r.outcome == TfCorrector::Outcome::PassedThrough && !mappings.empty()) mapped = mappings.apply(t.header.frame_id, t.child_frame_id);
    if (r.outcome == TfCorrector::Outcome::PassedThrough && mapped.action == FrameMappings::Action::Unchanged) {
      if (out) out->transforms.push_back(t);  // unchanged, bit for bit
      continue;
    }
    if (!out) {  // the first transform that is not passed through: copy those before it
      out = boost::make_shared<tf2_msgs::TFMessage>();
      out->transforms.reserve(in.size());
      out->transforms.assign(in.begin(), in.begin() + long(k));
    }
    if (r.outcome == TfCorrector::Outcome::PassedThrough) {
      if (mapped.action == FrameMappings::Action::Renamed) {  // deleted: left out
        out->transforms.push_back(t);
        out->transforms.back().header.frame_id.assign(mapped.parent.data(), mapped.parent.size());
        out->transforms.back().child_frame_id.assign(mapped.child.data(), mapped.child.size());
      }
    } else if (r.outcome == TfCorrector::Outcome::Corrected) {
      out->transforms.emplace_back();
      geometry_msgs::TransformStamped& c = out->transforms.back();
      c.header = t.header;  // the input stamp
      c.child_frame_id.assign(r.child.data(), r.child.size());
      poseToMsg(r.pose, &c.transform.translation, &c.transform.rotation);
    }
  }
  if (!out) return msg;
  return out;
}

}  // namespace emtc
