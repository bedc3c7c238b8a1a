#include "emtc/ros/bag_streams.h"

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>

#include <cstdio>
#include <limits>
#include <map>
#include <set>

#include "emtc/io/atomic_file.hpp"
#include "emtc/ros/msg_conversions.h"

namespace emtc {

namespace {

std::string frameList(const std::set<std::string>& frames) {
  std::string s;
  int n = 0;
  for (const std::string& f : frames) {
    if (n++ == 20) return s + ", ...";
    s += (s.empty() ? "" : ", ") + f;
  }
  return s.empty() ? "none" : s;
}

}  // namespace

std::vector<PoseStream> readBagStreams(const std::string& path, const std::vector<BagStreamRequest>& requests, const std::string& tf_topic,
                                       const std::string& tf_static_topic) {
  rosbag::Bag bag;
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw InputError(path + ": cannot read as a rosbag: " + e.what());
  }
  try {
    rosbag::View view(bag, rosbag::TopicQuery(std::vector<std::string>{tf_topic, tf_static_topic}));
    if (view.size() == 0) throw InputError(path + ": no messages on " + tf_topic + " or " + tf_static_topic);
    // First pass: the stamps' span, so that tf2 keeps the whole recording (its default is 10 s).
    ros::Time lo = ros::TIME_MAX, hi = ros::TIME_MIN;
    std::set<std::string> frames;
    for (const rosbag::MessageInstance& m : view) {
      const auto msg = m.instantiate<tf2_msgs::TFMessage>();
      if (!msg) throw InputError(path + ": topic " + m.getTopic() + " holds " + m.getDataType() + ", not tf2_msgs/TFMessage");
      for (const auto& t : msg->transforms) {
        if (!t.header.stamp.isZero()) {
          lo = std::min(lo, t.header.stamp);
          hi = std::max(hi, t.header.stamp);
        }
        frames.insert(t.header.frame_id);
        frames.insert(t.child_frame_id);
      }
    }
    for (const BagStreamRequest& r : requests) {
      for (const std::string* f : {&r.parent, &r.child}) {
        if (!frames.count(*f)) throw InputError(path + ": frame '" + *f + "' is not in " + tf_topic + " or " + tf_static_topic + " (frames: " + frameList(frames) + ")");
      }
    }
    const double span = hi > lo ? (hi - lo).toSec() : 0.0;
    tf2::BufferCore buffer(ros::Duration(span + 10.0));
    std::map<std::string, std::vector<ros::Time>> stamps;  // per child frame, of its /tf transforms
    std::set<std::string> children;
    for (const BagStreamRequest& r : requests) children.insert(r.child);
    for (const rosbag::MessageInstance& m : view) {
      const auto msg = m.instantiate<tf2_msgs::TFMessage>();
      const bool is_static = m.getTopic() == tf_static_topic;
      for (auto t : msg->transforms) {
        if (t.header.frame_id.empty() || t.child_frame_id.empty()) continue;
        if (!buffer.setTransform(t, "bag", is_static)) continue;  // NaN or self-parented: tf2 refuses it
        if (!is_static && children.count(t.child_frame_id)) stamps[t.child_frame_id].push_back(t.header.stamp);
      }
    }
    std::vector<PoseStream> out;
    for (const BagStreamRequest& r : requests) {
      PoseStream s;
      s.source = path + " (" + r.child + " in " + r.parent + ")";
      auto& ts = stamps[r.child];
      if (ts.empty()) throw InputError(path + ": frame '" + r.child + "' is never the child of a transform on " + tf_topic + " (a moving frame is needed)");
      std::sort(ts.begin(), ts.end());
      std::string last_error;
      for (std::size_t i = 0; i < ts.size(); ++i) {
        if (i > 0 && ts[i] == ts[i - 1]) {
          ++s.duplicates;
          continue;
        }
        try {
          const auto t = buffer.lookupTransform(r.parent, r.child, ts[i]);
          Posed p = poseFromMsg(t.transform);
          if (!p.position.allFinite() || std::abs(p.orientation.norm() - 1) > 1e-3) {
            ++s.dropouts;
            continue;
          }
          p.orientation.normalize();
          s.samples.push_back({ts[i].toSec(), p, 0});
        } catch (const tf2::TransformException& e) {
          ++s.dropouts;  // a link of the chain missing at that time
          last_error = e.what();
        }
      }
      if (s.samples.size() < 2) {
        throw InputError(path + ": no transform from '" + r.parent + "' to '" + r.child + "' at the stamps of '" + r.child + "'" +
                         (last_error.empty() ? std::string() : " (tf2: " + last_error + ")"));
      }
      out.push_back(std::move(s));
    }
    return out;
  } catch (const rosbag::BagException& e) {
    throw InputError(path + ": " + e.what());
  }
}

void writeBagStreams(const std::string& path, const std::vector<BagStreamOut>& streams, const std::string& tf_topic) {
  // Written under a temporary name and renamed: an interrupted run leaves no half bag at `path`.
  const std::string target = io::replaceablePath(path);
  struct Item {
    double t;
    const BagStreamOut* s;
    const StampedPose* p;
  };
  std::vector<Item> items;
  for (const BagStreamOut& s : streams) {
    for (const StampedPose& p : s.stream->samples) items.push_back({p.t + s.stamp_offset_s, &s, &p});
  }
  std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.t < b.t; });
  const std::string tmp = io::temporaryPathFor(target);
  try {
    rosbag::Bag bag(tmp, rosbag::bagmode::Write);
    for (const Item& it : items) {
      if (!(it.t > 0)) throw InputError(path + ": stamp " + std::to_string(it.t) + " s is not a positive ROS time");
      Posed p = it.p->pose;
      p.position *= it.s->to_metres;
      tf2_msgs::TFMessage msg;
      msg.transforms.push_back(transformToMsg(p, it.s->parent, it.s->child, ros::Time(it.t)));
      bag.write(tf_topic, ros::Time(it.t), msg);
    }
    bag.close();
  } catch (const rosbag::BagException& e) {
    io::removeTemporary(tmp);
    throw InputError(path + ": cannot write: " + e.what());
  } catch (...) {
    io::removeTemporary(tmp);
    throw;
  }
  io::commitTemporary(tmp, target, path);
}

}  // namespace emtc
