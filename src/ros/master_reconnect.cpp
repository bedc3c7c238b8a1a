#include "emtc/ros/master_reconnect.h"

#include <ros/connection_manager.h>
#include <ros/master.h>
#include <ros/network.h>
#include <ros/param.h>
#include <ros/ros.h>
#include <ros/xmlrpc_manager.h>
#include <xmlrpcpp/XmlRpc.h>

#include <chrono>
#include <vector>

namespace emtc {

namespace {

// A call on this process's own slave API (the XML-RPC server every ROS node runs).
bool callSelf(const std::string& method, XmlRpc::XmlRpcValue& args, XmlRpc::XmlRpcValue& result) {
  std::string host;
  uint32_t port = 0;
  if (!ros::network::splitURI(ros::XMLRPCManager::instance()->getServerURI(), host, port)) return false;
  XmlRpc::XmlRpcClient client(host.c_str(), int(port), "/");
  return client.execute(method.c_str(), args, result) && result.getType() == XmlRpc::XmlRpcValue::TypeArray && result.size() >= 3 &&
         int(result[0]) == 1;
}

}  // namespace

MasterReconnect& MasterReconnect::instance() {
  static MasterReconnect watcher;
  return watcher;
}

MasterReconnect::MasterReconnect() { thread_ = std::thread([this] { watch(); }); }

MasterReconnect::~MasterReconnect() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  stop_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void MasterReconnect::addService(const std::string& name) {
  std::lock_guard<std::mutex> lock(mutex_);
  services_.insert(name);
}

void MasterReconnect::removeService(const std::string& name) {
  std::lock_guard<std::mutex> lock(mutex_);
  services_.erase(name);
}

void MasterReconnect::watch() {
  bool lost = false;
  std::string run_id;
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_.wait_for(lock, std::chrono::seconds(1), [this] { return stopping_; })) {
    lock.unlock();
    if (ros::isStarted() && !ros::isShuttingDown()) {
      if (!ros::master::check()) {
        if (!lost) ROS_WARN("emtc: the ROS master at %s does not answer; going on over the connections already made", ros::master::getURI().c_str());
        lost = true;
      } else {
        // A new master has a new /run_id: one restarted within a second is seen by that alone.
        std::string id;
        ros::param::get("/run_id", id);
        const bool restarted = lost || (!id.empty() && !run_id.empty() && id != run_id);
        if (!id.empty()) run_id = id;
        if (restarted) {
          lost = false;
          ROS_WARN("emtc: the ROS master answers again; registering this process's topics and services with it");
          try {
            reregister();
            ++reregistrations_;
          } catch (const XmlRpc::XmlRpcException& e) {
            // An answer of an unexpected shape (another master implementation) must not end the
            // process: what was registered stays, and the next restart tries again.
            ROS_ERROR("emtc: registering with the restarted master failed: %s", e.getMessage().c_str());
          }
        }
      }
    }
    lock.lock();
  }
}

void MasterReconnect::reregister() {
  const std::string me = ros::this_node::getName();
  const std::string api = ros::XMLRPCManager::instance()->getServerURI();
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = me;
  // Publications: [[topic, type], ...].
  if (callSelf("getPublications", args, result)) {
    for (int i = 0; i < result[2].size(); ++i) {
      XmlRpc::XmlRpcValue reg, res, pay;
      reg[0] = me;
      reg[1] = result[2][i][0];
      reg[2] = result[2][i][1];
      reg[3] = api;
      ros::master::execute("registerPublisher", reg, res, pay, false);
    }
  }
  // The publishers each subscription is connected to now (getBusInfo: [id, publisher URI,
  // direction "i", transport, topic, connected, ...]).
  std::map<std::string, std::set<std::string>> connected;
  XmlRpc::XmlRpcValue bus;
  if (callSelf("getBusInfo", args, bus)) {
    for (int i = 0; i < bus[2].size(); ++i) {
      XmlRpc::XmlRpcValue& c = bus[2][i];
      if (c.size() >= 5 && std::string(c[2]) == "i") connected[std::string(c[4])].insert(std::string(c[1]));
    }
  }
  // Subscriptions: registered, and told of the publishers the new master already knows, with
  // those still connected kept (a publisher update drops every publisher it does not list).
  if (callSelf("getSubscriptions", args, result)) {
    for (int i = 0; i < result[2].size(); ++i) {
      const std::string topic = result[2][i][0];
      XmlRpc::XmlRpcValue reg, res, pay;
      reg[0] = me;
      reg[1] = topic;
      reg[2] = result[2][i][1];
      reg[3] = api;
      if (!ros::master::execute("registerSubscriber", reg, res, pay, false)) continue;
      if (pay.getType() != XmlRpc::XmlRpcValue::TypeArray || pay.size() == 0) continue;
      std::set<std::string> uris = connected[topic];
      for (int k = 0; k < pay.size(); ++k) uris.insert(std::string(pay[k]));
      XmlRpc::XmlRpcValue update, out;
      update[0] = std::string("/master");
      update[1] = topic;
      int k = 0;
      for (const std::string& u : uris) update[2][k++] = u;
      callSelf("publisherUpdate", update, out);
    }
  }
  // Services: rosrpc://host:port of this process's TCPROS server.
  std::set<std::string> services;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    services = services_;
  }
  const std::string service_api = "rosrpc://" + ros::network::getHost() + ":" + std::to_string(ros::ConnectionManager::instance()->getTCPPort());
  for (const std::string& s : services) {
    XmlRpc::XmlRpcValue reg, res, pay;
    reg[0] = me;
    reg[1] = s;
    reg[2] = service_api;
    reg[3] = api;
    ros::master::execute("registerService", reg, res, pay, false);
  }
}

}  // namespace emtc
