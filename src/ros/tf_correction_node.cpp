#include "emtc/ros/tf_correction_node.h"
#include "emtc/ros/master_reconnect.h"

#include <ros/package.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "emtc/calibration/compile.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "emtc/ros/calibration_exchange.h"
#include "emtc/ros/msg_conversions.h"
#include "emtc/ros/robot_model_check.h"
#include "emtc/ros/tf_message_correction.h"

namespace emtc {

std::shared_ptr<const Calibrationd> asCorrected(std::shared_ptr<const Calibrationd> c, bool exact, const std::string& what) {
  if (!c) return c;
  if (exact) {
    if (!c->compiled()) return c;
    ROS_INFO("emtc: %s: correcting with the exact model (~exact), not its compiled form", what.c_str());
    return std::make_shared<const Calibrationd>(c->exact());
  }
  if (const TricubicLattice<double>* l = c->compiled()) {
    ROS_INFO("emtc: %s: correcting with its compiled form (%dx%dx%d cells, deviation from the exact model at most %g %s and %g deg)",
             what.c_str(), l->cells()[0], l->cells()[1], l->cells()[2], l->deviation().max_position,
             std::string(toString(c->lengthUnit())).c_str(), l->deviation().max_rotation * 180 / M_PI);
    return c;
  }
  if (!c->notCompiled().empty()) {
    ROS_INFO("emtc: %s: correcting with the exact model (the file says: %s)", what.c_str(), c->notCompiled().c_str());
    return c;
  }
  const auto start = std::chrono::steady_clock::now();
  std::string note;
  auto compiled = std::make_shared<const Calibrationd>(forCorrection(*c, false, &note));
  if (!note.empty()) {
    ROS_INFO("emtc: %s: %s (%.0f ms)", what.c_str(), note.c_str(),
             std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  return note.empty() ? c : compiled;
}

std::shared_ptr<const Calibrationd> loadCalibration(const std::string& location, bool exact) {
  return asCorrected(std::make_shared<const Calibrationd>(io::readCalibration(resolveCalibrationLocation(location))), exact, location);
}

NodeConfig readNodeConfig(const ros::NodeHandle& pnh) {
  XmlRpc::XmlRpcValue params;
  ros::param::get(pnh.getNamespace(), params);  // the whole private namespace, one dictionary
  return readNodeConfig(params, pnh.getNamespace());
}

TfCorrectionNode::TfCorrectionNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : TfCorrectionNode(nh, pnh, readNodeConfig(pnh)) {}

TfCorrectionNode::TfCorrectionNode(ros::NodeHandle nh, ros::NodeHandle pnh, const NodeConfig& node)
    : nh_(nh), pnh_(pnh), node_(node) {
  TfCorrector::Config config;
  config.tracker_frame = node.tracker_frame;
  config.out_of_volume = node.out_of_volume;
  config.max_future_ns = std::int64_t(std::llround(node.max_future_stamp * 1e9));
  config.time_jump_back_ns = std::int64_t(std::llround(node.time_jump_back * 1e9));
  // Same topic in and out: publish only corrected frames, under new names (loop guard).
  config.republish_others = nh_.resolveName("tf_raw") != nh_.resolveName("tf");

  // Each file read once, however many sensors share it. With ~wait_for_calibration a file that
  // does not exist yet leaves its sensors uncalibrated until it is published or reloaded.
  config.allow_uncalibrated = node.wait_for_calibration;
  std::map<std::string, std::shared_ptr<const Calibrationd>> loaded;
  auto calibrationFor = [&](const std::string& location, const std::string& where) -> std::shared_ptr<const Calibrationd> {
    if (!loaded.count(location)) {
      if (node.wait_for_calibration && !std::filesystem::exists(CalibrationExchange::key(location))) {
        ROS_WARN("emtc: %s: '%s' does not exist yet; passing the readings as measured until it is written", where.c_str(), location.c_str());
        loaded[location] = nullptr;
      } else {
        try {
          loaded[location] = loadCalibration(location, node.exact);
        } catch (const InputError& e) {
          throw InputError(where + ": " + e.what());
        }
      }
    }
    return loaded[location];
  };
  for (std::size_t i = 0; i < node.sensors.size(); ++i) {
    const NodeConfig::Sensor& s = node.sensors[i];
    const std::string where = "parameter '" + pnh_.resolveName("sensors") + "[" + std::to_string(i) + "]'";
    config.sensors.push_back({s.frame, s.output_frame, calibrationFor(s.calibration, where)});
    calibration_locations_.push_back(s.calibration);
  }
  for (std::size_t i = 0; i < node.poses.size(); ++i) {
    const NodeConfig::PoseTopic& t = node.poses[i];
    const std::string where = "parameter '" + pnh_.resolveName("poses") + "[" + std::to_string(i) + "]'";
    if (nh_.resolveName(t.output) == nh_.resolveName(t.input)) throw InputError(where + ": 'output' is the input topic");
    TfCorrector::Config pc;
    pc.tracker_frame = config.tracker_frame;
    pc.out_of_volume = config.out_of_volume;
    pc.max_future_ns = config.max_future_ns;
    pc.time_jump_back_ns = config.time_jump_back_ns;
    pc.republish_others = false;
    pc.allow_uncalibrated = node.wait_for_calibration;
    pc.sensors.push_back({nh_.resolveName(t.input), nh_.resolveName(t.output), calibrationFor(t.calibration, where)});
    auto topic = std::make_unique<PoseTopic>();
    topic->corrector = std::make_unique<TfCorrector>(std::move(pc));
    topic->input = t.input;
    topic->output = t.output;
    topic->covariance_output = t.covariance_output;
    pose_topics_.push_back(std::move(topic));
    pose_locations_.push_back(t.calibration);
  }
  if (config.sensors.empty()) {
    ROS_INFO("emtc: correcting %zu pose topic(s), no tf frames", pose_topics_.size());
    advertiseAndSubscribe();
    subscribeExchange();
    return;
  }
  config.calibration_from_tracker = calibrationFrameTransform(config.tracker_frame);
  // A calibration fitted with --register rigid knows where the tracker frame sits in the frame
  // its table was recorded in (a robot base, the room): published once, latched, on tf_static.
  const std::string& registration_frame = node.registration_frame;
  std::optional<geometry_msgs::TransformStamped> registration_tf;
  if (!registration_frame.empty()) {
    const std::string where = "parameter '" + pnh_.resolveName("registration_frame") + "'";
    if (!config.sensors.front().calibration) throw InputError(where + ": needs the calibration at start (not with ~wait_for_calibration)");
    const auto& cal = *config.sensors.front().calibration;
    if (!cal.registration()) {
      throw InputError(where + ": the calibration '" + calibration_locations_.front() +
                       "' has no registration (fit it with emtc_fit --register rigid)");
    }
    if (registration_frame == config.tracker_frame) throw InputError(where + ": is the tracker frame itself");
    // reference_from_tracker = (tracker_from_reference)^-1, lengths to metres.
    Posed reference_from_tracker = cal.registration()->trackerFromReference().inverse();
    reference_from_tracker.position *= metresPer(cal.lengthUnit());
    const geometry_msgs::TransformStamped m = transformToMsg(reference_from_tracker, registration_frame, config.tracker_frame, ros::Time::now());
    registration_tf = m;
  }
  corrector_ = std::make_unique<TfCorrector>(std::move(config));
  checkRobotModel();
  last_counters_ = corrector_->counters();
  last_diag_ = ros::WallTime::now();

  if (registration_tf) {
    registration_broadcaster_ = std::make_unique<tf2_ros::StaticTransformBroadcaster>();
    registration_broadcaster_->sendTransform(*registration_tf);
    ROS_INFO("emtc: tracker frame '%s' registered in '%s' (static tf from the calibration's registration)",
             registration_tf->child_frame_id.c_str(), registration_tf->header.frame_id.c_str());
  }
  mappings_ = FrameMappings(node.mappings, pnh_.resolveName("mappings"));
  if (!node.rigid_pairs.empty()) rigid_pairs_ = std::make_unique<RigidPairMonitor>(node.rigid_pairs, 10'000'000, 10, pnh_.resolveName("rigid_pairs"));
  if (node.static_tf || !mappings_.empty()) {
    // Latched: a late subscriber gets the last message, so each one holds every static transform.
    static_ = std::make_unique<StaticTransforms>(mappings_);
  }
  advertiseAndSubscribe();
  diag_timer_ = nh_.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_->update(); });

  subscribeExchange();

  std::string frames;
  for (const SensorFrame& s : corrector_->config().sensors) frames += " " + s.frame + "->" + s.output_frame;
  ROS_INFO("emtc: correcting%s in '%s' (%s -> %s, %s, out_of_volume %s)", frames.c_str(),
           corrector_->config().tracker_frame.c_str(), nh_.resolveName("tf_raw").c_str(), nh_.resolveName("tf").c_str(),
           corrector_->config().republish_others ? "republishing all other frames" : "corrected frames only",
           std::string(toString(node_.out_of_volume)).c_str());
}

TfCorrectionNode::~TfCorrectionNode() {
  MasterReconnect::instance().removeService(pnh_.resolveName("reload"));
  for (long id : exchange_ids_) CalibrationExchange::instance().unsubscribe(id);
}

void TfCorrectionNode::advertiseAndSubscribe() {
  // Once, last: publishers before the subscriptions whose callbacks use them. MasterReconnect
  // registers all of it again with a master that restarts (the handles, and their connections, stay).
  for (auto& t : pose_topics_) {
    t->pub = nh_.advertise<geometry_msgs::PoseStamped>(t->output, 100);
    if (!t->covariance_output.empty()) t->covariance_pub = nh_.advertise<geometry_msgs::PoseWithCovarianceStamped>(t->covariance_output, 100);
  }
  if (corrector_) {
    if (static_) {
      // Latched: a late subscriber gets the last message, so each one holds every static transform.
      static_pub_ = nh_.advertise<tf2_msgs::TFMessage>("tf_static", 10, true);
    }
    pub_ = nh_.advertise<tf2_msgs::TFMessage>("tf", 100);
    updater_ = std::make_unique<diagnostic_updater::Updater>(nh_, pnh_);
    updater_->setHardwareID("emtc:" + corrector_->config().tracker_frame);
    updater_->add("tf correction", this, &TfCorrectionNode::diagnose);
  }
  for (auto& t : pose_topics_) {
    PoseTopic* raw = t.get();
    t->sub = nh_.subscribe<geometry_msgs::PoseStamped>(
        t->input, 100, [this, raw](const geometry_msgs::PoseStamped::ConstPtr& m) { onPose(*raw, m); }, ros::VoidConstPtr(),
        ros::TransportHints().tcpNoDelay());
  }
  if (corrector_) {
    if (static_) static_sub_ = nh_.subscribe("tf_static_raw", 10, &TfCorrectionNode::onStaticTf, this);
    sub_ = nh_.subscribe("tf_raw", 100, &TfCorrectionNode::onTf, this, ros::TransportHints().tcpNoDelay());
  }
  reload_srv_ = pnh_.advertiseService("reload", &TfCorrectionNode::onReload, this);
  MasterReconnect::instance().addService(pnh_.resolveName("reload"));
}

void TfCorrectionNode::subscribeExchange() {
  // A calibration another nodelet of this process writes to one of our files replaces ours
  // between two messages (under mutex_, which every message holds while it is corrected).
  std::set<std::string> locations(calibration_locations_.begin(), calibration_locations_.end());
  locations.insert(pose_locations_.begin(), pose_locations_.end());
  for (const std::string& location : locations) {
    exchange_ids_.push_back(CalibrationExchange::instance().subscribe(location, [this, location](const std::shared_ptr<const Calibrationd>& given) {
      // (Compiled before the lock: the stream is not held up while a lattice is built.)
      const std::shared_ptr<const Calibrationd> c = asCorrected(given, node_.exact, location);
      std::lock_guard<std::mutex> lock(mutex_);
      for (std::size_t i = 0; i < calibration_locations_.size(); ++i) {
        if (corrector_ && calibration_locations_[i] == location) corrector_->setCalibration(i, c);
      }
      for (std::size_t i = 0; i < pose_topics_.size(); ++i) {
        if (pose_locations_[i] == location) pose_topics_[i]->corrector->setCalibration(0, c);
      }
      ++swaps_;
      ROS_INFO("emtc: calibration '%s' swapped in (from this process)", location.c_str());
    }));
  }
}

std::optional<Posed> TfCorrectionNode::calibrationFrameTransform(const std::string& tracker_frame) {
  const std::string& calibration_frame = node_.calibration_frame;
  if (calibration_frame.empty() || calibration_frame == tracker_frame) return std::nullopt;
  const double timeout = node_.calibration_frame_timeout;
  // From tf first (a static transform, a robot_state_publisher), then from the URDF's fixed joints.
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer, nh_);
  std::string err;
  if (buffer.canTransform(calibration_frame, tracker_frame, ros::Time(0), ros::Duration(timeout), &err)) {
    const auto t = buffer.lookupTransform(calibration_frame, tracker_frame, ros::Time(0));
    Posed x = poseFromMsg(t.transform);
    x.orientation.normalize();
    ROS_INFO("emtc: correcting in calibration frame '%s' (transform from tf)", calibration_frame.c_str());
    return x;
  }
  std::string xml;
  if (nh_.getParam("robot_description", xml)) {
    if (const auto x = fixedTransformFromUrdf(xml, "parameter '" + nh_.resolveName("robot_description") + "'", calibration_frame, tracker_frame)) {
      ROS_INFO("emtc: correcting in calibration frame '%s' (transform from the URDF's fixed joints)", calibration_frame.c_str());
      return x;
    }
  }
  throw InputError("parameter '" + pnh_.resolveName("calibration_frame") + "': no fixed transform from '" + tracker_frame + "' to '" +
                   calibration_frame + "' in tf within " + std::to_string(timeout) + " s, nor through fixed joints of robot_description");
}

void TfCorrectionNode::checkRobotModel() {
  // ~urdf names a file; otherwise robot_description, as robot_state_publisher reads it.
  const std::string& file = node_.urdf;
  std::string xml, source;
  if (!file.empty()) {
    std::ifstream in(file);
    if (!in) throw InputError("parameter '" + pnh_.resolveName("urdf") + "': cannot open '" + file + "'");
    std::stringstream buf;
    buf << in.rdbuf();
    xml = buf.str();
    source = file;
  } else if (nh_.getParam("robot_description", xml)) {
    source = "parameter '" + nh_.resolveName("robot_description") + "'";
  } else {
    return;
  }
  std::vector<std::string> outputs;
  for (const SensorFrame& s : corrector_->config().sensors) outputs.push_back(s.output_frame);
  for (const std::string& f : checkOutputFramesAgainstUrdf(xml, source, outputs, corrector_->config().tracker_frame)) {
    ROS_WARN("emtc: output frame '%s' is not a link of the robot model in %s", f.c_str(), source.c_str());
  }
}

void TfCorrectionNode::rearmAll() {
  // Under mutex_. The tf corrector and every pose topic's forget their frames' stamp order.
  if (corrector_) corrector_->rearm();
  for (auto& t : pose_topics_) t->corrector->rearm();
}

std::int64_t TfCorrectionNode::clockNowNs() {
  // Under mutex_. ROS time (sim time from /clock when /use_sim_time); 0 before the first /clock.
  const std::int64_t now = ros::Time::isValid() ? stampNs(ros::Time::now()) : 0;
  // The clock went back (a looping bag's /clock, a restarted simulation): as tf2's listener
  // clears its buffer, every frame's stamp order starts again.
  if (now > 0 && now < last_clock_ns_) {
    ROS_WARN("emtc: time went back by %.3f s; every frame's stamps start again", 1e-9 * double(last_clock_ns_ - now));
    rearmAll();
  }
  if (now > 0) last_clock_ns_ = now;
  return now;
}

void TfCorrectionNode::onPose(PoseTopic& topic, const geometry_msgs::PoseStamped::ConstPtr& msg) {
  const TfCorrector::Config& config = topic.corrector->config();
  const std::string& parent = msg->header.frame_id.empty() ? config.tracker_frame : msg->header.frame_id;
  TfCorrector::Result r;
  std::optional<Eigen::Matrix<double, 6, 6>> covariance;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const std::int64_t now = clockNowNs();
    const Posed measured = poseFromMsg(msg->pose);
    r = topic.corrector->process(parent, config.sensors[0].frame, stampNs(msg->header.stamp), measured, now);
    // Under the same lock: the covariance from the calibration that corrected this pose.
    if (r.outcome == TfCorrector::Outcome::Corrected && topic.covariance_pub) {
      covariance = topic.corrector->covariance(0, measured);
      if (!covariance) ++topic.without_error_model;
    }
  }
  if (r.outcome == TfCorrector::Outcome::DroppedFuture) {
    ROS_WARN_THROTTLE(5.0, "emtc: pose on '%s' stamped %.3f s, more than %.3f s after the clock; dropped", config.sensors[0].frame.c_str(),
                      msg->header.stamp.toSec(), node_.max_future_stamp);
  }
  if (r.outcome == TfCorrector::Outcome::WrongParent) {
    ROS_WARN_THROTTLE(5.0, "emtc: pose on '%s' is in frame '%s', not the tracker frame '%s'; dropped", config.sensors[0].frame.c_str(),
                      msg->header.frame_id.c_str(), config.tracker_frame.c_str());
  }
  if (r.outcome != TfCorrector::Outcome::Corrected) return;
  geometry_msgs::PoseStamped c;
  c.header = msg->header;
  poseToMsg(r.pose, &c.pose.position, &c.pose.orientation);
  topic.pub.publish(c);
  if (covariance) {
    geometry_msgs::PoseWithCovarianceStamped w;
    w.header = msg->header;
    w.pose.pose = c.pose;
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) w.pose.covariance[std::size_t(6 * i + j)] = (*covariance)(i, j);
    topic.covariance_pub.publish(w);
  } else if (topic.covariance_pub) {
    ROS_WARN_THROTTLE(30.0, "emtc: '%s': the calibration has no error model (refit it with this emtc's emtc_fit); no covariance published",
                      config.sensors[0].frame.c_str());
  }
}

void TfCorrectionNode::onTf(const tf2_msgs::TFMessage::ConstPtr& msg) {
  tf2_msgs::TFMessage::ConstPtr out;
  bool any_corrected = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const std::int64_t now = clockNowNs();
    out = correctTfMessage(*corrector_, mappings_, msg, [&](const geometry_msgs::TransformStamped& t, const TfCorrector::Result& r) {
      any_corrected |= r.outcome == TfCorrector::Outcome::Corrected;
      if (r.outcome == TfCorrector::Outcome::WrongParent) {
        ROS_WARN_THROTTLE(5.0, "emtc: sensor frame '%s' arrives with parent '%s', not the tracker frame '%s'; dropped",
                          t.child_frame_id.c_str(), t.header.frame_id.c_str(), corrector_->config().tracker_frame.c_str());
      } else if (r.outcome == TfCorrector::Outcome::DroppedInvalid) {
        ROS_WARN_THROTTLE(5.0, "emtc: sensor frame '%s': NaN, infinite or absurd values, or a non-unit quaternion; dropped", t.child_frame_id.c_str());
      } else if (r.outcome == TfCorrector::Outcome::DroppedFuture) {
        ROS_WARN_THROTTLE(5.0, "emtc: sensor frame '%s' stamped %.3f s, more than %.3f s after the clock (%.3f s); dropped",
                          t.child_frame_id.c_str(), t.header.stamp.toSec(), node_.max_future_stamp, 1e-9 * double(now));
      } else if (r.outcome == TfCorrector::Outcome::Corrected && rigid_pairs_) {
        const int started = rigid_pairs_->observe(t.child_frame_id, stampNs(t.header.stamp), r.pose.position);
        if (started >= 0) {
          const RigidPairStatus st = rigid_pairs_->status()[std::size_t(started)];
          const RigidPair& p = rigid_pairs_->pairs()[std::size_t(started)];
          ROS_WARN("emtc: rigid pair '%s'-'%s' disagrees by %.1f mm (tolerance %.1f mm) near [%.3f, %.3f, %.3f] m: the calibration "
                   "does not fit there (metal moved, or outside the calibrated volume)",
                   p.a.c_str(), p.b.c_str(), 1000 * st.last_error, 1000 * p.tolerance, st.where.x(), st.where.y(), st.where.z());
        }
      }
    }, now);
  }
  if (!out->transforms.empty()) pub_.publish(out);
  // Once: when correcting began (the start-up time bench/startup.sh reports is read off this line).
  if (any_corrected && !first_corrected_.exchange(true)) {
    ROS_INFO("emtc: first corrected transform published at wall time %.6f s", ros::WallTime::now().toSec());
  }
}

void TfCorrectionNode::onStaticTf(const tf2_msgs::TFMessage::ConstPtr& msg) {
  bool changed = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const geometry_msgs::TransformStamped& t : msg->transforms) {
      changed = static_->add({t.header.frame_id, t.child_frame_id, stampNs(t.header.stamp), poseFromMsg(t.transform)}) || changed;
    }
  }
  if (!changed) return;
  tf2_msgs::TFMessage out;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const FrameTransform& t : static_->all()) {
      out.transforms.push_back(transformToMsg(t.pose, t.parent, t.child, ros::Time().fromNSec(std::uint64_t(t.stamp_ns))));
    }
  }
  static_pub_.publish(out);
}

bool TfCorrectionNode::onReload(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  // Read everything first; swap only when every file is good, so a bad file changes nothing.
  std::map<std::string, std::shared_ptr<const Calibrationd>> loaded;
  try {
    for (const auto* list : {&calibration_locations_, &pose_locations_}) {
      for (const std::string& loc : *list) {
        if (!loaded.count(loc)) loaded[loc] = loadCalibration(loc, node_.exact);
      }
    }
  } catch (const std::exception& e) {
    res.success = false;
    res.message = std::string("kept the previous calibration: ") + e.what();
    ROS_ERROR("emtc: reload failed, %s", res.message.c_str());
    return true;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  // A reload also re-arms the stamp order: whatever time the frames are at now goes out.
  rearmAll();
  for (std::size_t i = 0; i < calibration_locations_.size(); ++i) corrector_->setCalibration(i, loaded[calibration_locations_[i]]);
  for (std::size_t i = 0; i < pose_topics_.size(); ++i) pose_topics_[i]->corrector->setCalibration(0, loaded[pose_locations_[i]]);
  res.success = true;
  res.message = "reloaded " + std::to_string(loaded.size()) + " calibration file(s)";
  ROS_INFO("emtc: %s", res.message.c_str());
  return true;
}

void TfCorrectionNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) {
  std::lock_guard<std::mutex> lock(mutex_);
  const ros::WallTime now = ros::WallTime::now();
  const double dt = std::max(1e-6, (now - last_diag_).toSec());
  const auto& counters = corrector_->counters();
  long dropped = 0;
  std::string outside_volume, silent;
  for (std::size_t i = 0; i < counters.size(); ++i) {
    const SensorCounters& c = counters[i];
    const SensorCounters& l = last_counters_[i];
    const std::string& f = corrector_->config().sensors[i].frame;
    stat.add(f + " input rate (Hz)", (c.received - l.received) / dt);
    stat.add(f + " output rate (Hz)", (c.published - l.published) / dt);
    stat.add(f + " dropped (invalid)", c.dropped_invalid);
    stat.add(f + " dropped (stale stamp)", c.dropped_stale);
    stat.add(f + " dropped (stamp in the future)", c.dropped_future);
    stat.add(f + " time jumps back", c.time_jumps_back);
    stat.add(f + " dropped (out of volume)", c.dropped_out_of_volume);
    stat.add(f + " dropped (wrong parent)", c.wrong_parent);
    stat.add(f + " out of volume", c.out_of_volume);
    stat.add(f + " mean correction inside the volume (m)", c.corrected_inside > 0 ? c.correction_sum / double(c.corrected_inside) : 0.0);
    dropped += (c.dropped_invalid - l.dropped_invalid) + (c.wrong_parent - l.wrong_parent) + (c.dropped_future - l.dropped_future);
    // Arriving but none of it going out (stale or future stamps, bad values, the wrong parent):
    // the one failure a user cannot see in an output that looks merely quiet.
    if (c.received > l.received && c.published == l.published) silent += (silent.empty() ? "" : ", ") + f;
    // Mostly outside the calibrated volume: the corrections there are the edge's (clamp) or none.
    const long seen = c.received - l.received, outside = c.out_of_volume - l.out_of_volume;
    if (seen > 0 && 2 * outside > seen) outside_volume += (outside_volume.empty() ? "" : ", ") + f;
  }
  long uncalibrated = 0;
  for (std::size_t i = 0; i < counters.size(); ++i) uncalibrated += counters[i].uncalibrated - last_counters_[i].uncalibrated;
  stat.add("calibrations swapped in", swaps_);
  stat.add("registered again with a restarted master", MasterReconnect::instance().reregistrations());
  std::string disagreeing;
  if (rigid_pairs_) {
    for (const RigidPairStatus& st : rigid_pairs_->status()) {
      const RigidPair& p = rigid_pairs_->pairs()[st.pair];
      const std::string name = "rigid pair " + p.a + "-" + p.b;
      stat.add(name + " checks", st.checks);
      stat.add(name + " disagreements", st.disagreements);
      stat.add(name + " median error (m)", st.median_error);
      if (st.disagreeing) {
        disagreeing += (disagreeing.empty() ? "" : "; ") + name + " off by " + std::to_string(int(std::lround(1000 * st.last_error))) +
                       " mm near [" + std::to_string(st.where.x()) + ", " + std::to_string(st.where.y()) + ", " + std::to_string(st.where.z()) + "] m";
      }
    }
  }
  if (!silent.empty()) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "receiving but publishing nothing for: " + silent + " (see the dropped counts)");
  } else if (!disagreeing.empty()) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "calibration does not fit: " + disagreeing);
  } else if (!outside_volume.empty()) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "mostly outside the calibrated volume: " + outside_volume);
  } else if (uncalibrated > 0) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "waiting for a calibration: passing readings as measured");
  } else if (dropped > 0) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "dropping sensor transforms");
  } else {
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "correcting");
  }
  last_counters_ = counters;
  last_diag_ = now;
}

}  // namespace emtc
