// emtc: writing a file so that a reader sees the old content or the new, never half of it.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

#include "emtc/core/error.hpp"

namespace emtc::io {

/// Writes `content` to a temporary file beside `path`, syncs it, then renames it over `path`.
/// On failure the temporary is removed and whatever was at `path` stays as it was.
inline void writeFileAtomically(const std::string& path, const std::string& content) {
  std::string tmp = path + ".tmp.XXXXXX";
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) throw InputError(path + ": cannot create temporary file: " + std::strerror(errno));
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t w = ::write(fd, p, left);
    if (w < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw InputError(path + ": write failed: " + std::strerror(err));
    }
    p += w;
    left -= std::size_t(w);
  }
  // mkstemp creates 0600; a calibration or table is an ordinary shared file.
  ::fchmod(fd, 0644);
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw InputError(path + ": write failed: " + std::strerror(err));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw InputError(path + ": cannot replace file: " + std::strerror(err));
  }
}

/// Appends `text` with one write() and syncs it: a kill never leaves half a row (a table that
/// grows row by row while recording, so that a restart resumes with everything recorded).
inline void appendDurably(const std::string& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT, 0644);
  if (fd < 0) throw InputError(path + ": cannot open for appending: " + std::strerror(errno));
  const bool ok = ::write(fd, text.data(), text.size()) == ssize_t(text.size()) && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok) throw InputError(path + ": write failed");
}

}  // namespace emtc::io
