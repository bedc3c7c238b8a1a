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

/// The file a write to `path` really replaces. A symlink is followed to its final target (so the
/// link stays a link and the target gets the new content, as `cp` would do); anything that exists
/// and is not a regular file (a device such as /dev/full, a directory, a FIFO) is refused, because
/// renaming a temporary file onto it would replace the device node itself.
inline std::string replaceablePath(const std::string& path) {
  std::string target = path;
  for (int hops = 0;; ++hops) {
    struct stat st;
    if (::lstat(target.c_str(), &st) != 0) {
      if (errno == ENOENT) return target;  // a new file (possibly the target of a dangling link)
      throw InputError(path + ": cannot stat: " + std::strerror(errno));
    }
    if (S_ISREG(st.st_mode)) return target;
    if (!S_ISLNK(st.st_mode)) {
      throw InputError(path + (target == path ? "" : " (-> " + target + ")") +
                       ": not a regular file (a device, directory or FIFO); emtc writes its files only to regular files");
    }
    if (hops >= 40) throw InputError(path + ": too many levels of symbolic links");
    std::string link(4096, '\0');
    const ssize_t n = ::readlink(target.c_str(), link.data(), link.size());
    if (n < 0) throw InputError(path + ": cannot read symbolic link: " + std::strerror(errno));
    link.resize(std::size_t(n));
    if (!link.empty() && link.front() != '/') {
      const std::size_t slash = target.rfind('/');
      if (slash != std::string::npos) link = target.substr(0, slash + 1) + link;
    }
    target = link;
  }
}

/// A new, empty, uniquely named file beside `target` (the result of replaceablePath), for a writer
/// that needs a file name (rosbag). Pair with commitTemporary or removeTemporary.
inline std::string temporaryPathFor(const std::string& target) {
  std::string tmp = target + ".tmp.XXXXXX";
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) throw InputError(target + ": cannot create temporary file: " + std::strerror(errno));
  ::close(fd);
  return tmp;
}

/// Removes a temporary file left by a failed write (errors ignored: there is nothing to keep).
inline void removeTemporary(const std::string& tmp) noexcept { ::unlink(tmp.c_str()); }

/// Syncs the finished temporary `tmp` and renames it over `target`; on failure removes it and
/// leaves `target` as it was. `path` is the name the user gave, for the message.
inline void commitTemporary(const std::string& tmp, const std::string& target, const std::string& path) {
  const int fd = ::open(tmp.c_str(), O_RDONLY);
  // mkstemp creates 0600; a calibration, table or bag is an ordinary shared file.
  const bool ok = fd >= 0 && ::fchmod(fd, 0644) == 0 && ::fsync(fd) == 0;
  const int err = errno;
  if (fd >= 0) ::close(fd);
  if (!ok) {
    removeTemporary(tmp);
    throw InputError(path + ": write failed: " + std::strerror(err));
  }
  if (std::rename(tmp.c_str(), target.c_str()) != 0) {
    const int rename_err = errno;
    removeTemporary(tmp);
    throw InputError(path + ": cannot replace file: " + std::strerror(rename_err));
  }
}

/// Writes `content` to a temporary file beside `path`, syncs it, then renames it over `path`
/// (over a symlink's target; a device or directory is refused). On failure the temporary is
/// removed and whatever was at `path` stays as it was.
inline void writeFileAtomically(const std::string& path, const std::string& content) {
  const std::string target = replaceablePath(path);
  const std::string tmp = temporaryPathFor(target);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_TRUNC);
  if (fd < 0) {
    const int err = errno;
    removeTemporary(tmp);
    throw InputError(path + ": cannot open temporary file: " + std::strerror(err));
  }
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t w = ::write(fd, p, left);
    if (w < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      removeTemporary(tmp);
      throw InputError(path + ": write failed: " + std::strerror(err));
    }
    p += w;
    left -= std::size_t(w);
  }
  if (::close(fd) != 0) {
    const int err = errno;
    removeTemporary(tmp);
    throw InputError(path + ": write failed: " + std::strerror(err));
  }
  commitTemporary(tmp, target, path);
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
