// emtc: factorisations already made, kept for the fits that need them again.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <utility>

namespace emtc {

/// Matrices already made (a QR's triangular factor), by what they were made from bit for bit: a
/// tag and a key matrix. Cross-validation fits each grid size at every smoothing to the same
/// folds, and the stations' part of those fits' QR is the same for all of them (made once, each
/// smoothing then reduces only its penalty against it). Thread-safe; a new matrix is made outside
/// the lock, so two threads asking for the same one at once both make it (the same values).
class FactorCache {
 public:
  using Matrix = Eigen::MatrixXd;

  /// make() for (tag, key), once per distinct pair.
  template <typename Make>
  std::shared_ptr<const Matrix> get(long tag, const Matrix& key, Make make) {
    const std::uint64_t h = fingerprint(tag, key);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (auto found = find(h, tag, key)) return found;
    }
    auto made = std::make_shared<const Matrix>(make());
    std::lock_guard<std::mutex> lock(mutex_);
    if (auto found = find(h, tag, key)) return found;  // another thread made it meanwhile
    entries_.emplace(h, Entry{tag, key, made});
    return made;
  }

  /// Distinct matrices held.
  std::size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return entries_.size();
  }

 private:
  struct Entry {
    long tag;
    Matrix key;
    std::shared_ptr<const Matrix> value;
  };

  std::shared_ptr<const Matrix> find(std::uint64_t h, long tag, const Matrix& key) const {
    const auto range = entries_.equal_range(h);
    for (auto it = range.first; it != range.second; ++it) {
      const Entry& e = it->second;
      if (e.tag == tag && e.key.rows() == key.rows() && e.key.cols() == key.cols() &&
          std::memcmp(e.key.data(), key.data(), sizeof(double) * std::size_t(key.size())) == 0)
        return e.value;
    }
    return nullptr;
  }

  /// FNV-1a over the tag, the shape and the values' bits (equal keys: equal hashes; a collision
  /// only costs the comparison of the keys).
  static std::uint64_t fingerprint(long tag, const Matrix& key) {
    std::uint64_t h = 1469598103934665603ull;
    auto mix = [&h](std::uint64_t v) { h = (h ^ v) * 1099511628211ull; };
    mix(std::uint64_t(tag));
    mix(std::uint64_t(key.rows()));
    mix(std::uint64_t(key.cols()));
    for (Eigen::Index i = 0; i < key.size(); ++i) {
      std::uint64_t bits;
      std::memcpy(&bits, key.data() + i, sizeof bits);
      mix(bits);
    }
    return h;
  }

  mutable std::mutex mutex_;
  std::multimap<std::uint64_t, Entry> entries_;
};

}  // namespace emtc
