#include "emtc/ros/self_calibration_node.h"
#include "emtc/ros/master_reconnect.h"

#include <std_msgs/String.h>
#include <visualization_msgs/MarkerArray.h>

#include <filesystem>
#include <limits>
#include <fstream>

#include "emtc/io/atomic_file.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "emtc/io/table_csv.hpp"
#include "emtc/ros/calibration_exchange.h"
#include "emtc/ros/msg_conversions.h"

namespace emtc {

namespace {

std::string stringParam(const ros::NodeHandle& pnh, const std::string& name, const std::string& fallback, bool required) {
  XmlRpc::XmlRpcValue v;
  if (!pnh.getParam(name, v)) {
    if (required) throw InputError("parameter '" + pnh.resolveName(name) + "' must be set");
    return fallback;
  }
  if (v.getType() != XmlRpc::XmlRpcValue::TypeString || static_cast<std::string>(v).empty()) {
    throw InputError("parameter '" + pnh.resolveName(name) + "' must be a non-empty string");
  }
  return static_cast<std::string>(v);
}

double numberParam(const ros::NodeHandle& pnh, const std::string& name, double fallback, double min_exclusive) {
  XmlRpc::XmlRpcValue v;
  if (!pnh.getParam(name, v)) return fallback;
  double x = 0;
  if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) x = int(v);
  else if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) x = double(v);
  else throw InputError("parameter '" + pnh.resolveName(name) + "' must be a number");
  if (!std::isfinite(x) || !(x > min_exclusive)) {
    throw InputError("parameter '" + pnh.resolveName(name) + "' must be greater than " + io::formatExact(min_exclusive));
  }
  return x;
}

}  // namespace

SelfCalibrationNode::SelfCalibrationNode(ros::NodeHandle nh, ros::NodeHandle pnh) : nh_(nh), pnh_(pnh), updater_(nh, pnh) {
  tracker_frame_ = stringParam(pnh_, "tracker_frame", "", true);
  sensor_frame_ = stringParam(pnh_, "sensor_frame", "", true);
  reference_frame_ = stringParam(pnh_, "reference_frame", "", true);
  marker_frame_ = stringParam(pnh_, "marker_frame", "", true);
  table_path_ = stringParam(pnh_, "table", "", true);
  calibration_path_ = stringParam(pnh_, "calibration", "", true);
  correction_node_ = stringParam(pnh_, "correction_node", "", false);
  const std::string unit = stringParam(pnh_, "length_unit", "m", false);
  const auto u = parseLengthUnit(unit);
  if (!u) throw InputError("parameter '" + pnh_.resolveName("length_unit") + "': '" + unit + "' (m, cm, mm, ft, in)");
  unit_ = *u;
  const double per_m = 1.0 / metresPer(unit_);  // parameters in metres where not in length_unit

  SelfCalibrationOptions o;
  o.unit = unit_;
  o.min_stations = std::size_t(numberParam(pnh_, "min_stations", 30, 3.5));
  o.refit_every = std::size_t(numberParam(pnh_, "refit_every", 10, 0.5));
  o.refit_growth = numberParam(pnh_, "refit_growth", o.refit_growth, -std::numeric_limits<double>::infinity());
  if (!(o.refit_growth >= 0 && o.refit_growth <= 10)) {
    throw InputError("parameter '" + pnh_.resolveName("refit_growth") + "' must be 0..10 (a fraction of the fitted stations; 0: refit_every alone)");
  }
  o.holdout_every = int(numberParam(pnh_, "holdout_every", 5, 1.5));
  o.window_s = numberParam(pnh_, "window", 20, 1);
  // Lengths in the files' unit (length_unit); defaults as emtc_pair's, converted from metres.
  o.pairing.voxel = numberParam(pnh_, "voxel", 0.05 * per_m, 0);
  o.pairing.still_speed = numberParam(pnh_, "still_speed", 0.01 * per_m, 0);
  o.pairing.still_rate = numberParam(pnh_, "still_rate", 3, 0);
  o.pairing.max_gap = numberParam(pnh_, "max_gap", 0.05, 0);
  // A changed region: how long it is relearnt (s; 0: probed again at the next swap), and whether
  // moving samples there are stations too.
  o.relearn_s = numberParam(pnh_, "relearn", 120, -std::numeric_limits<double>::infinity());
  if (o.relearn_s < 0) throw InputError("parameter '" + pnh_.resolveName("relearn") + "' must be at least 0 (s; 0: probed again at the next swap)");
  if (pnh_.hasParam("relearn_moving") && !pnh_.getParam("relearn_moving", o.relearn_moving)) {
    throw InputError("parameter '" + pnh_.resolveName("relearn_moving") + "' must be true or false");
  }
  // The physics model as a candidate of model auto (off: seconds a refit; SelfCalibrationOptions::selection).
  bool physics = false;
  if (pnh_.hasParam("physics") && !pnh_.getParam("physics", physics)) {
    throw InputError("parameter '" + pnh_.resolveName("physics") + "' must be true or false");
  }
  if (physics) o.selection.physics = PhysicsSpec{};
  XmlRpc::XmlRpcValue offset;
  if (pnh_.getParam("time_offset", offset)) {
    if (offset.getType() == XmlRpc::XmlRpcValue::TypeString && static_cast<std::string>(offset) == "auto") {
    } else if (offset.getType() == XmlRpc::XmlRpcValue::TypeDouble || offset.getType() == XmlRpc::XmlRpcValue::TypeInt) {
      o.pairing.time_offset = offset.getType() == XmlRpc::XmlRpcValue::TypeInt ? double(int(offset)) : double(offset);
    } else {
      throw InputError("parameter '" + pnh_.resolveName("time_offset") + "' must be 'auto' or seconds");
    }
  }
  const std::string model = stringParam(pnh_, "model", "auto", false);
  if (model == "auto") {
    o.request.model_auto = true;
  } else if (model == "ridge" || parseModelType(model)) {
    o.request.model = model;
  } else {
    throw InputError("parameter '" + pnh_.resolveName("model") + "': unknown model '" + model + "' (auto, polynomial, ridge, rbf, grid, lookup, gp, physics)");
  }
  int order = 0;
  if (pnh_.getParam("order", order)) {
    if (order < 0 || order > kMaxOrder) throw InputError("parameter '" + pnh_.resolveName("order") + "' must be 0.." + std::to_string(kMaxOrder));
    o.request.order = order;
  }
  calibrator_ = std::make_unique<SelfCalibrator>(o);
  for (const std::string* f : {&table_path_, &calibration_path_}) {
    const std::filesystem::path dir = std::filesystem::path(*f).parent_path();
    std::error_code ec;
    if (!dir.empty()) std::filesystem::create_directories(dir, ec);
    if (ec) throw InputError("parameter '" + pnh_.resolveName(f == &table_path_ ? "table" : "calibration") + "': cannot create " + dir.string());
  }

  // Resume: the table on disk holds every station recorded so far, and the changes that
  // retired some (online/live_table.hpp); replayed in order they give the same stations.
  {
    const LiveTable t = io::readLiveTable(table_path_, unit_);
    if (t.has_header) table_stamped_ = t.stamped;
    table_has_header_ = t.has_header;
    calibrator_->restore(t);
    if (!t.records.empty()) {
      ROS_INFO("emtc self-calibration: %s holds %zu stations (%zu in use); resuming", table_path_.c_str(), t.stationRows(),
               calibrator_->stationCount());
    }
  }
  if (std::filesystem::exists(calibration_path_)) {
    try {
      calibrator_->setActive(std::make_shared<const Calibrationd>(io::readCalibration(calibration_path_)));
      ROS_INFO("emtc self-calibration: %s is the active calibration", calibration_path_.c_str());
    } catch (const InputError& e) {
      ROS_WARN("emtc self-calibration: %s: %s; it will be replaced by the first fit", calibration_path_.c_str(), e.what());
    }
  }

  const bool one_topic = nh_.resolveName("tf_raw") == nh_.resolveName("tf");
  raw_sub_ = nh_.subscribe<tf2_msgs::TFMessage>("tf_raw", 1000, [this, one_topic](const tf2_msgs::TFMessage::ConstPtr& m) { onTf(m, true); },
                                                 ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  if (!one_topic) {
    tf_sub_ = nh_.subscribe<tf2_msgs::TFMessage>("tf", 1000, [this](const tf2_msgs::TFMessage::ConstPtr& m) { onTf(m, false); },
                                                  ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  }
  markers_pub_ = pnh_.advertise<visualization_msgs::MarkerArray>("markers", 1, true);
  events_pub_ = pnh_.advertise<std_msgs::String>("events", 10, true);
  refit_srv_ = pnh_.advertiseService("refit", &SelfCalibrationNode::onRefit, this);
  reset_srv_ = pnh_.advertiseService("reset", &SelfCalibrationNode::onReset, this);
  for (const char* srv : {"refit", "reset"}) MasterReconnect::instance().addService(pnh_.resolveName(srv));  // after a master restart
  updater_.setHardwareID("emtc:" + tracker_frame_ + "/" + sensor_frame_);
  updater_.add("self-calibration", this, &SelfCalibrationNode::diagnose);
  diag_timer_ = nh_.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_.update(); });
  marker_timer_ = nh_.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { publishMarkers(); });
  worker_ = std::thread([this] { work(); });
  ROS_INFO("emtc self-calibration: '%s' in '%s' (tf_raw) against '%s' in '%s' (tf); table %s, calibration %s, model %s",
           sensor_frame_.c_str(), tracker_frame_.c_str(), marker_frame_.c_str(), reference_frame_.c_str(), table_path_.c_str(),
           calibration_path_.c_str(), model.c_str());
}

SelfCalibrationNode::~SelfCalibrationNode() {
  for (const char* srv : {"refit", "reset"}) MasterReconnect::instance().removeService(pnh_.resolveName(srv));
  {
    std::lock_guard<std::mutex> lock(work_mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void SelfCalibrationNode::onTf(const tf2_msgs::TFMessage::ConstPtr& msg, bool raw) {
  // Only copies into the calibrator's buffers: the pairing and fitting run in the worker.
  for (const geometry_msgs::TransformStamped& t : msg->transforms) {
    const bool em = t.header.frame_id == tracker_frame_ && t.child_frame_id == sensor_frame_;
    const bool ref = t.header.frame_id == reference_frame_ && t.child_frame_id == marker_frame_;
    if (!(raw ? em || (ref && !tf_sub_) : ref)) continue;
    Posed p = poseFromMsg(t.transform);
    if (!p.position.allFinite() || !p.orientation.coeffs().allFinite() || std::abs(p.orientation.norm() - 1) > 1e-3) continue;
    p.orientation.normalize();
    if (em) calibrator_->addEm(t.header.stamp.toSec(), p);
    else calibrator_->addReference(t.header.stamp.toSec(), p);
    if (em) {
      std::lock_guard<std::mutex> lock(status_mutex_);
      recent_path_.push_back(p.position / metresPer(unit_));
      if (recent_path_.size() > 2400) recent_path_.pop_front();
    }
  }
}

void SelfCalibrationNode::work() {
  while (true) {
    {
      std::unique_lock<std::mutex> lock(work_mutex_);
      wake_.wait_for(lock, std::chrono::milliseconds(500), [this] { return stop_; });
      if (stop_) return;
    }
    try {
      if (reset_requested_.exchange(false)) {
        calibrator_->reset();
        // Nothing saved is lost: the old table is kept beside the new one.
        if (std::filesystem::exists(table_path_)) {
          const std::string kept = table_path_ + "." + std::to_string(ros::WallTime::now().sec) + ".bak";
          std::filesystem::rename(table_path_, kept);
          table_has_header_ = false;  // the next row begins a new file
          ROS_INFO("emtc self-calibration: reset; the old table is %s", kept.c_str());
        }
      }
      long superseded = 0;
      std::vector<EnvironmentChange> changes;
      const std::vector<LiveStation> fresh = calibrator_->collect(&superseded, &changes);
      if (!fresh.empty() || !changes.empty()) appendRecords(changes, fresh);
      for (const EnvironmentChange& c : changes) {
        std_msgs::String e;
        e.data = "change: " + describe(c);
        events_pub_.publish(e);
        ROS_WARN("emtc self-calibration: environment changed: %s", describe(c).c_str());
      }
      if (refit_requested_.exchange(false) || calibrator_->refitDue()) refit();
    } catch (const std::exception& e) {
      ROS_ERROR_THROTTLE(10.0, "emtc self-calibration: %s", e.what());
    }
  }
}

std::string SelfCalibrationNode::describe(const EnvironmentChange& c) const {
  auto v = [](const Eigen::Vector3d& p) {
    return "[" + io::formatFixed(p.x(), 3) + ", " + io::formatFixed(p.y(), 3) + ", " + io::formatFixed(p.z(), 3) + "]";
  };
  const std::string u(toString(unit_));
  return "region " + v(c.region.min()) + " .. " + v(c.region.max()) + " " + u + " (tracker frame): error " + io::formatFixed(c.residual, 4) +
         " " + u + " above " + io::formatFixed(c.threshold, 4) + "; " + std::to_string(c.retired) + " stations retired, re-learning";
}

void SelfCalibrationNode::appendRecords(const std::vector<EnvironmentChange>& changes, const std::vector<LiveStation>& stations) {
  std::string rows;
  if (!std::filesystem::exists(table_path_) || std::filesystem::file_size(table_path_) == 0) {
    rows += "# recorded by emtc self-calibration: true = '" + marker_frame_ + "' in '" + reference_frame_ + "', measured = '" + sensor_frame_ +
            "' in '" + tracker_frame_ + "'; lengths in " + std::string(toString(unit_)) +
            "\n# t: EM clock (s); kind: still, or moving (taken while a changed region is relearnt); a later row supersedes an earlier"
            "\n# one of its kind in its voxel; a change line retires the stations before it around its region (emtc_fit keeps them)"
            "\n# fit with emtc_fit --register hand-eye\n";
  }
  // A file without its header (new, or holding only comments: a user's note before the first
  // row) gets it before the first row, or its rows would be read without their columns.
  if (!table_has_header_) {
    rows += io::liveTableHeader();
    table_stamped_ = true;
    table_has_header_ = true;
  }
  rows += io::liveTableRecords(changes, stations, table_stamped_);
  io::appendDurably(table_path_, rows);  // one write, synced: a kill never leaves half a row
  std::lock_guard<std::mutex> lock(status_mutex_);
  rows_written_ += long(stations.size());
}

void SelfCalibrationNode::refit() {
  calibrator_->refitStarted();
  CalibrationCandidate c;
  try {
    c = calibrator_->fitCandidate();
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(status_mutex_);
    last_fit_error_ = e.what();
    ROS_WARN_THROTTLE(10.0, "emtc self-calibration: refit failed: %s", e.what());
    return;
  }
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    last_candidate_ = c;
    last_fit_error_.clear();
    ++refits_;
  }
  ROS_INFO("emtc self-calibration: candidate on %zu stations (%.1f s): held-out error %.5f, active %.5f %s, on %zu held-out stations%s",
           c.stations, c.fit_seconds, c.holdout_error, c.active_holdout_error, toString(unit_).data(), c.judged,
           std::isnan(c.judged_since) ? "" : " recorded since the change");
  if (!c.better()) return;
  // The chosen model refitted to every station is what the correction uses; the one fitted
  // without the held-out stations stays the calibrator's yardstick for the next candidates.
  const std::shared_ptr<const Calibrationd> use = c.deployed ? c.deployed : c.calibration;
  io::writeCalibration(calibration_path_, *use, &c.report);  // atomic: temporary, then rename
  calibrator_->setActive(c.calibration, c.newest_station_t);
  const std::size_t took = CalibrationExchange::instance().publish(calibration_path_, use);
  if (took == 0 && !correction_node_.empty()) {
    std_srvs::Trigger call;
    const std::string service = correction_node_ + "/reload";
    if (!ros::service::call(service, call) || !call.response.success) {
      ROS_WARN("emtc self-calibration: %s failed: %s", service.c_str(), call.response.message.c_str());
    }
  }
  std::lock_guard<std::mutex> lock(status_mutex_);
  ++swaps_;
  last_swap_ = ros::WallTime::now();
  std_msgs::String e;
  e.data = "swap " + std::to_string(swaps_) + ": calibration on " + std::to_string(c.stations) + " stations, held-out error " +
           io::formatFixed(c.holdout_error, 5) + " " + std::string(toString(unit_)) + " (was " +
           (std::isfinite(c.active_holdout_error) ? io::formatFixed(c.active_holdout_error, 5) : std::string("none")) + ")";
  events_pub_.publish(e);
}

bool SelfCalibrationNode::onRefit(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  refit_requested_ = true;
  wake_.notify_all();
  res.success = true;
  res.message = "refit requested (" + std::to_string(calibrator_->stationCount()) + " stations)";
  return true;
}

bool SelfCalibrationNode::onReset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  reset_requested_ = true;
  wake_.notify_all();
  res.success = true;
  res.message = "reset requested: stations and the active calibration forgotten, the table kept as .bak";
  return true;
}

void SelfCalibrationNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) {
  const std::size_t n = calibrator_->stationCount(), held = calibrator_->heldOutCount();
  const auto offset = calibrator_->timeOffset();
  std::lock_guard<std::mutex> lock(status_mutex_);
  stat.add("stations", n);
  stat.add("held-out stations", held);
  stat.add("rows written", rows_written_);
  stat.add("time offset (s)", offset ? io::formatFixed(*offset, 4) : std::string("not yet estimated"));
  stat.add("refits", refits_);
  stat.add("swaps", swaps_);
  stat.add("last swap (s ago)", swaps_ ? io::formatFixed((ros::WallTime::now() - last_swap_).toSec(), 1) : std::string("never"));
  if (last_candidate_) {
    const CalibrationCandidate& c = *last_candidate_;
    stat.add("candidate held-out error (" + std::string(toString(unit_)) + ")", c.holdout_error);
    stat.add("active held-out error before it (" + std::string(toString(unit_)) + ")", c.active_holdout_error);
    stat.add("judged on", std::to_string(c.judged) + " held-out stations" + (std::isnan(c.judged_since) ? " (the most recent)" : " recorded since the change"));
    stat.add("hand-eye residual (" + std::string(toString(unit_)) + ")", c.hand_eye_rms);
    stat.add("last fit (s)", c.fit_seconds);
  }
  if (!last_fit_error_.empty()) stat.add("last fit error", last_fit_error_);
  stat.add("change threshold (" + std::string(toString(unit_)) + ")", calibrator_->changeThreshold());
  Eigen::AlignedBox3d covered;
  for (const LiveStation& s : calibrator_->stations()) covered.extend(s.station.measured.position);
  stat.add("coverage: stations' box (" + std::string(toString(unit_)) + ")",
           covered.isEmpty() ? std::string("none")
                             : io::formatFixed(covered.sizes().x(), 3) + " x " + io::formatFixed(covered.sizes().y(), 3) + " x " +
                                   io::formatFixed(covered.sizes().z(), 3));
  const std::vector<EnvironmentChange> changed = calibrator_->changedRegions();
  if (!changed.empty()) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "environment changed: " + describe(changed.back()));
  } else if (!offset) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "waiting for both streams to estimate the clock offset");
  } else if (!calibrator_->active()) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "collecting stations (" + std::to_string(n) + "), no calibration yet");
  } else {
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "calibrated, " + std::to_string(n) + " stations");
  }
}

void SelfCalibrationNode::publishMarkers() {
  // For RViz, in the tracker frame (metres): stations coloured by the active calibration's error
  // there (green 0 .. red at 3x its held-out error), correction arrows, the calibrated box, and
  // the empty voxels next to the sensor's recent path (where to go next).
  const double m = metresPer(unit_);
  const auto cal = calibrator_->active();
  const std::vector<LiveStation> stations = calibrator_->stations();
  visualization_msgs::MarkerArray out;
  auto marker = [&](const char* ns, int type) {
    visualization_msgs::Marker k;
    k.header.frame_id = tracker_frame_;
    k.header.stamp = ros::Time::now();
    k.ns = ns;
    k.id = 0;
    k.type = type;
    k.action = visualization_msgs::Marker::ADD;
    k.pose.orientation.w = 1;
    k.color.a = 1;
    return k;
  };
  auto point = [&](const Eigen::Vector3d& p) {
    geometry_msgs::Point q;
    q.x = p.x() * m;
    q.y = p.y() * m;
    q.z = p.z() * m;
    return q;
  };
  const double voxel = calibrator_->options().pairing.voxel;
  visualization_msgs::Marker dots = marker("stations", visualization_msgs::Marker::SPHERE_LIST);
  dots.scale.x = dots.scale.y = dots.scale.z = 0.3 * voxel * m;
  visualization_msgs::Marker arrows = marker("corrections", visualization_msgs::Marker::LINE_LIST);
  arrows.scale.x = 0.05 * voxel * m;
  arrows.color.r = arrows.color.g = arrows.color.b = 0.9f;
  double scale = NAN;
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    if (last_candidate_) scale = 3 * std::max(last_candidate_->holdout_error, 1e-12);
  }
  for (const LiveStation& s : stations) {
    dots.points.push_back(point(s.station.measured.position));
    std_msgs::ColorRGBA c;
    c.a = 1;
    c.b = s.held_out ? 1.0f : 0.0f;
    if (cal && cal->registration() && std::isfinite(scale)) {
      const Posed corrected = cal->correct(s.station.measured, OutOfVolume::Clamp).pose;
      const double err = (corrected.position - cal->registration()->toTracker(s.station.true_pose).position).norm();
      const float a = float(std::min(1.0, err / scale));
      c.r = a;
      c.g = 1 - a;
      arrows.points.push_back(point(s.station.measured.position));
      arrows.points.push_back(point(corrected.position));
    } else {
      c.r = c.g = 0.6f;
    }
    dots.colors.push_back(c);
  }
  out.markers.push_back(dots);
  out.markers.push_back(arrows);
  visualization_msgs::Marker box = marker("volume", visualization_msgs::Marker::LINE_LIST);
  box.scale.x = 0.1 * voxel * m;
  box.color.r = box.color.g = 1;
  if (cal) {
    const Eigen::AlignedBox3d& b = cal->volume().box;
    for (int e = 0; e < 12; ++e) {  // the 12 edges: corners differing in one coordinate
      const int axis = e / 4, rest = e % 4;
      Eigen::Vector3d p0, p1;
      for (int k = 0, bit = 0; k < 3; ++k) {
        if (k == axis) {
          p0[k] = b.min()[k];
          p1[k] = b.max()[k];
        } else {
          p0[k] = p1[k] = (rest >> bit++) & 1 ? b.max()[k] : b.min()[k];
        }
      }
      box.points.push_back(point(p0));
      box.points.push_back(point(p1));
    }
  }
  out.markers.push_back(box);
  visualization_msgs::Marker empty = marker("empty_voxels", visualization_msgs::Marker::CUBE_LIST);
  empty.scale.x = empty.scale.y = empty.scale.z = 0.9 * voxel * m;
  empty.color.r = 1;
  empty.color.g = 0.5f;
  empty.color.a = 0.25f;
  {
    std::set<std::tuple<long, long, long>> taken, shown;
    for (const LiveStation& s : stations) taken.insert(calibrator_->voxelOf(s.station.measured.position));
    std::lock_guard<std::mutex> lock(status_mutex_);
    for (std::size_t i = 0; i < recent_path_.size(); i += 24) {
      const auto [x, y, z] = calibrator_->voxelOf(recent_path_[i]);
      for (long dx = -1; dx <= 1; ++dx)
        for (long dy = -1; dy <= 1; ++dy)
          for (long dz = -1; dz <= 1; ++dz) {
            const auto k = std::make_tuple(x + dx, y + dy, z + dz);
            if (taken.count(k) || !shown.insert(k).second) continue;
            empty.points.push_back(point(voxel * Eigen::Vector3d(double(x + dx) + 0.5, double(y + dy) + 0.5, double(z + dz) + 0.5)));
          }
    }
  }
  out.markers.push_back(empty);
  markers_pub_.publish(out);
}

}  // namespace emtc
