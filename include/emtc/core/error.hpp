// emtc: electromagnetic tracker calibration.
// Exceptions thrown by the library. Every message names what was wrong and where.
#pragma once

#include <stdexcept>
#include <string>

namespace emtc {

/// A file or parameter could not be used: the message names the file, line, column or key.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A calibration cannot be fitted from this table (too few stations, rank-deficient design).
class FitError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace emtc
