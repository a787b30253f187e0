// depthcue: whole-file reads and all-or-nothing file writes.
//
// Every writer of depthcue::io goes through write_file_atomically(): the bytes
// go to a temporary file in the target's folder, which is flushed and renamed
// onto the target only when everything was written, so a failure (full disk,
// missing folder, a crash) never leaves a partial file under the target's name.
// PendingFile is the same mechanism split in two, for a tool that must either
// produce all of its outputs or none: create every PendingFile first (that checks
// the folders), write them, then commit() them together.
//
// Every error names the file. Thread-safety: reentrant; PendingFile is a
// move-only value owned by one thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "depthcue/status.h"

namespace depthcue::io {

/// Reads the whole file. Errors: kNotFound (no such file), kIoError (cannot be
/// opened or read, or a folder), kBadFormat when it is larger than max_bytes.
/// Every message starts with the path.
Status read_file(const std::string& path, std::vector<std::uint8_t>* bytes,
                 std::size_t max_bytes = std::size_t{1} << 32);

/// Writes `size` bytes to `path` all or nothing (temporary file + rename). The
/// new file gets the usual permissions (0666 minus the umask).
Status write_file_atomically(const std::string& path, const void* data, std::size_t size);
inline Status write_file_atomically(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  return write_file_atomically(path, bytes.data(), bytes.size());
}

/// A temporary file beside `target` ("<folder>/.<name>.<random>.tmp") that becomes
/// `target` on commit() and is removed otherwise (on destruction).
class PendingFile {
 public:
  PendingFile() = default;
  ~PendingFile();
  PendingFile(PendingFile&& other) noexcept;
  PendingFile& operator=(PendingFile&& other) noexcept;
  PendingFile(const PendingFile&) = delete;
  PendingFile& operator=(const PendingFile&) = delete;

  /// Creates the (empty) temporary file. Fails naming `target` when its folder
  /// does not exist or cannot be written.
  static Status create(const std::string& target, PendingFile* out);

  /// Replaces the temporary file's content with `bytes` and flushes it.
  Status write(const void* data, std::size_t size);
  Status write(const std::vector<std::uint8_t>& bytes) { return write(bytes.data(), bytes.size()); }
  /// Renames the temporary file onto the target (after at least one write()).
  Status commit();
  /// Removes the temporary file now (also done by the destructor).
  void discard();

  const std::string& target() const { return target_; }
  const std::string& temp_path() const { return temp_; }

 private:
  std::string target_;
  std::string temp_;
  int fd_ = -1;
  bool written_ = false;
};

/// The lower-case extension of `path` with its dot (".pfm"), or "" if none.
std::string lower_extension(const std::string& path);

}  // namespace depthcue::io
