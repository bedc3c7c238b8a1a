// emtc ROS 1 layer: surviving a restart of the ROS master.
//
// roscpp registers a process's topics and services with the master once, when they are made; a
// restarted master knows none of them, so nodes started after it cannot find this process's
// publications, and publishers started after it never reach its subscriptions. MasterReconnect
// asks the master once a second, on its own thread (a dead master must not stall any callback),
// and when it answers again after not answering, or answers with a new /run_id, registers with it
// every topic the process publishes and subscribes (read off the process's own slave API) and the
// services handed to it, without touching a handle: the connections already made stay up.
// One per process (every nodelet of a manager shares it).
#pragma once

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <set>
#include <string>
#include <thread>

namespace emtc {

class MasterReconnect {
 public:
  /// The process's watcher, started on first use.
  static MasterReconnect& instance();

  /// Services (resolved names) this process offers, to register again too (roscpp's list of
  /// them is not public).
  void addService(const std::string& name);
  void removeService(const std::string& name);

  /// Times the process has registered again with a master that came back.
  long reregistrations() const { return reregistrations_.load(); }

  ~MasterReconnect();
  MasterReconnect(const MasterReconnect&) = delete;
  MasterReconnect& operator=(const MasterReconnect&) = delete;

 private:
  MasterReconnect();
  void watch();
  void reregister();

  std::mutex mutex_;
  std::condition_variable stop_;
  bool stopping_ = false;
  std::set<std::string> services_;
  std::atomic<long> reregistrations_{0};
  // Last, and started in the constructor's body: the thread uses every member above (declared
  // first, it ran before they were constructed: ThreadSanitizer, bench/tsan_node.sh).
  std::thread thread_;
};

}  // namespace emtc
