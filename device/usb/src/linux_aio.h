// Linux native AIO (io_setup/io_submit/io_getevents/io_cancel) through raw system
// calls: FunctionFS endpoints support it (and Debian has no libaio in our set).
// Completions are signalled on an eventfd (IOCB_FLAG_RESFD).
//
// Thread-safety: submit()/cancel()/reap() may be called from any thread.
#pragma once

#include <linux/aio_abi.h>

#include <cstddef>
#include <cstdint>

#include "depthcue/status.h"

namespace depthcue::usb {

class LinuxAio {
 public:
  LinuxAio() = default;
  ~LinuxAio();
  LinuxAio(const LinuxAio&) = delete;
  LinuxAio& operator=(const LinuxAio&) = delete;

  /// Room for `max_events` operations in flight; creates the completion eventfd.
  Status init(unsigned max_events);
  /// Fills `cb` (PREAD or PWRITE of `size` bytes at `buf` on `fd`, tagged `tag`)
  /// and queues it. 0 or -errno.
  int submit(iocb* cb, int fd, bool write, void* buf, std::size_t size, std::uint64_t tag);
  /// Asks the kernel to cancel `cb`; its completion still arrives (res -ECONNRESET
  /// or the real result when it had completed). 0 or -errno.
  int cancel(iocb* cb);
  /// Completed operations, without waiting: up to `max` into `out`.
  int reap(io_event* out, int max);
  /// Readable when completions are waiting; read 8 bytes to clear it.
  int event_fd() const { return efd_; }
  void clear_event();

 private:
  aio_context_t ctx_ = 0;
  int efd_ = -1;
};

}  // namespace depthcue::usb
