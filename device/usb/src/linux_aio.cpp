#include "linux_aio.h"

#include <sys/eventfd.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace depthcue::usb {

LinuxAio::~LinuxAio() {
  if (ctx_ != 0) ::syscall(SYS_io_destroy, ctx_);  // cancels and waits for what is in flight
  if (efd_ >= 0) ::close(efd_);
}

Status LinuxAio::init(unsigned max_events) {
  efd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (efd_ < 0) return {StatusCode::kIoError, std::string("eventfd: ") + std::strerror(errno)};
  if (::syscall(SYS_io_setup, max_events, &ctx_) != 0)
    return {StatusCode::kIoError, std::string("io_setup(") + std::to_string(max_events) +
                                      "): " + std::strerror(errno) + " (see /proc/sys/fs/aio-max-nr)"};
  return Status::ok();
}

int LinuxAio::submit(iocb* cb, int fd, bool write, void* buf, std::size_t size, std::uint64_t tag) {
  std::memset(cb, 0, sizeof *cb);
  cb->aio_data = tag;
  cb->aio_lio_opcode = write ? IOCB_CMD_PWRITE : IOCB_CMD_PREAD;
  cb->aio_fildes = static_cast<std::uint32_t>(fd);
  cb->aio_buf = reinterpret_cast<std::uint64_t>(buf);
  cb->aio_nbytes = size;
  cb->aio_offset = 0;
  cb->aio_flags = IOCB_FLAG_RESFD;
  cb->aio_resfd = static_cast<std::uint32_t>(efd_);
  iocb* list[1] = {cb};
  for (;;) {
    const long r = ::syscall(SYS_io_submit, ctx_, 1L, list);
    if (r == 1) return 0;
    if (r < 0 && errno == EINTR) continue;
    return r < 0 ? -errno : -EAGAIN;
  }
}

int LinuxAio::cancel(iocb* cb) {
  io_event ev{};
  const long r = ::syscall(SYS_io_cancel, ctx_, cb, &ev);
  return r == 0 ? 0 : -errno;
}

int LinuxAio::reap(io_event* out, int max) {
  timespec zero{0, 0};
  for (;;) {
    const long r = ::syscall(SYS_io_getevents, ctx_, 0L, static_cast<long>(max), out, &zero);
    if (r < 0 && errno == EINTR) continue;
    return r < 0 ? -errno : static_cast<int>(r);
  }
}

void LinuxAio::clear_event() {
  std::uint64_t v = 0;
  while (::read(efd_, &v, sizeof v) == static_cast<ssize_t>(sizeof v)) {
  }
}

}  // namespace depthcue::usb
