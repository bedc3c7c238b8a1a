// The benchmarks' console reporter that also keeps each run's time by name, so that a
// benchmark's Finalize can print ratios of runs made in the same process.
#pragma once

#include <benchmark/benchmark.h>

#include <map>
#include <string>
#include <vector>

namespace emtc::bench {

class RecordingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      // Of repeated runs only the median is kept (a filtered or single run has no aggregates).
      if (r.run_type == Run::RT_Aggregate && r.aggregate_name != "median") continue;
      const double to_ns = r.time_unit == benchmark::kMillisecond ? 1e6 : r.time_unit == benchmark::kMicrosecond ? 1e3 : 1;
      real_ns_[r.benchmark_name()] = r.GetAdjustedRealTime() * to_ns;
      cpu_ns_[r.benchmark_name()] = r.GetAdjustedCPUTime() * to_ns;
    }
    ConsoleReporter::ReportRuns(runs);
  }

 protected:
  /// Wall time per iteration of the run named `name`, ns; negative when it was not run.
  double realNs(const std::string& name) const { return find(real_ns_, name, false); }
  /// CPU time per iteration of the run named `name`, ns; negative when it was not run.
  double cpuNs(const std::string& name) const { return find(cpu_ns_, name, false); }
  /// CPU time of the first run whose name begins with `prefix` (names carry their arguments), ns.
  double cpuNsOfPrefix(const std::string& prefix) const { return find(cpu_ns_, prefix, true); }

 private:
  static double find(const std::map<std::string, double>& m, const std::string& key, bool prefix) {
    if (!prefix) {
      const auto it = m.find(key);
      return it == m.end() ? -1.0 : it->second;
    }
    for (auto it = m.lower_bound(key); it != m.end() && it->first.compare(0, key.size(), key) == 0; ++it) return it->second;
    return -1.0;
  }
  std::map<std::string, double> real_ns_, cpu_ns_;
};

}  // namespace emtc::bench
