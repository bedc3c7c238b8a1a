// emtc fuzzing: what every harness shares. A harness asserts invariants with EMTC_FUZZ_CHECK,
// which aborts (so libFuzzer saves the input as a crash) naming the invariant broken.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "emtc/core/error.hpp"

#define EMTC_FUZZ_CHECK(cond, what)                                                    \
  do {                                                                                 \
    if (!(cond)) {                                                                     \
      std::fprintf(stderr, "emtc fuzz invariant broken: %s (%s)\n", what, #cond);     \
      std::abort();                                                                    \
    }                                                                                  \
  } while (0)

namespace emtc::fuzz {

/// An InputError must say where: the source name given to the parser, with a line or a key.
inline void checkNamesWhere(const InputError& e, const std::string& source, std::string_view also) {
  const std::string w = e.what();
  EMTC_FUZZ_CHECK(w.find(source) != std::string::npos, "the error names the file");
  EMTC_FUZZ_CHECK(also.empty() || w.find(also) != std::string::npos, "the error names a line or a key");
}

/// Reads fixed-size values off the front of the fuzzer's data (zeros when it runs out).
class Bytes {
 public:
  Bytes(const unsigned char* d, std::size_t n) : d_(d), n_(n) {}
  template <typename T>
  T take() {
    T v{};
    unsigned char* out = reinterpret_cast<unsigned char*>(&v);
    for (std::size_t i = 0; i < sizeof(T); ++i) out[i] = i_ < n_ ? d_[i_++] : 0;
    return v;
  }
  std::string_view rest() const { return {reinterpret_cast<const char*>(d_ + i_), n_ - i_}; }
  bool empty() const { return i_ >= n_; }

 private:
  const unsigned char* d_;
  std::size_t n_, i_ = 0;
};

}  // namespace emtc::fuzz
