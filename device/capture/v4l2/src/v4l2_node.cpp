#include "v4l2_node.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace depthcue::capture::v4l2 {
namespace {

int xioctl(int fd, unsigned long request, void* arg) {
  int r;
  do {
    r = ::ioctl(fd, request, arg);
  } while (r < 0 && errno == EINTR);
  return r;
}

std::string errno_text(int e) { return std::string(std::strerror(e)) + " (errno " + std::to_string(e) + ")"; }

/// The Status for a failed call on a node: the code by errno, the message naming
/// the node and the call.
Status node_error(const std::string& path, const char* what, int e) {
  switch (e) {
    case EBUSY:
      return {StatusCode::kUnavailable,
              path + " is busy: " + what + " failed with EBUSY (another process is streaming from it or holds its buffers)"};
    case ENOENT:
    case ENODEV:
    case ENXIO:
      return {StatusCode::kNotFound, path + ": " + what + ": the device is gone: " + errno_text(e)};
    case EACCES:
    case EPERM:
      return {StatusCode::kUnavailable, path + ": " + what + ": permission denied (is the user in the 'video' group?)"};
    case ENOSPC:
      return {StatusCode::kUnavailable, path + ": " + what + ": not enough bandwidth or memory on the bus (ENOSPC)"};
    case ENOMEM:
      return {StatusCode::kUnavailable, path + ": " + what + ": the driver is out of memory (ENOMEM)"};
    case ENOTTY:
      return {StatusCode::kInvalidArgument, path + ": " + what + " is not supported (ENOTTY): not a V4L2 capture device?"};
    default:
      return {StatusCode::kInternal, path + ": " + what + " failed: " + errno_text(e)};
  }
}

std::string caps_text(std::uint32_t c) {
  std::string s;
  auto add = [&](std::uint32_t bit, const char* name) {
    if (c & bit) s += (s.empty() ? "" : ", ") + std::string(name);
  };
  add(V4L2_CAP_VIDEO_CAPTURE, "video capture");
  add(V4L2_CAP_VIDEO_CAPTURE_MPLANE, "multi-planar video capture");
  add(V4L2_CAP_VIDEO_OUTPUT, "video output");
  add(V4L2_CAP_VIDEO_OUTPUT_MPLANE, "multi-planar video output");
  add(V4L2_CAP_VIDEO_M2M, "memory-to-memory");
  add(V4L2_CAP_META_CAPTURE, "metadata capture");
  add(V4L2_CAP_STREAMING, "streaming");
  add(V4L2_CAP_READWRITE, "read/write");
  return s.empty() ? "none" : s;
}

}  // namespace

std::unique_ptr<V4l2Node> V4l2Node::open(const Request& rq, Status* status) {
  std::unique_ptr<V4l2Node> out;
  *status = [&]() -> Status {
    const std::string& path = rq.path;
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
      const int e = errno;
      if (e == ENOENT || e == ENOTDIR)
        return {StatusCode::kNotFound, "no V4L2 device " + path + " (no such file)"};
      return node_error(path, "stat", e);
    }
    if (!S_ISCHR(st.st_mode))
      return {StatusCode::kInvalidArgument, path + " is not a device node (not a character device)"};

    std::unique_ptr<V4l2Node> n(new V4l2Node());
    n->info_.path = path;
    n->fd_ = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (n->fd_ < 0) return node_error(path, "open", errno);
    const int fd = n->fd_;

    // --- QUERYCAP: a single-planar video capture node with streaming I/O.
    v4l2_capability cap{};
    if (xioctl(fd, VIDIOC_QUERYCAP, &cap) != 0) {
      const int e = errno;
      if (e == ENOTTY || e == EINVAL) return {StatusCode::kInvalidArgument, path + " is not a V4L2 device (VIDIOC_QUERYCAP failed)"};
      return node_error(path, "VIDIOC_QUERYCAP", e);
    }
    n->info_.driver = reinterpret_cast<const char*>(cap.driver);
    n->info_.card = reinterpret_cast<const char*>(cap.card);
    n->info_.bus_info = reinterpret_cast<const char*>(cap.bus_info);
    const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
      std::string why = path + " (" + n->info_.driver + ", '" + n->info_.card + "') is not a video capture node (capabilities: " +
                        caps_text(caps) + ")";
      if (caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE) why += "; multi-planar capture is not supported";
      return {StatusCode::kInvalidArgument, why};
    }
    if (!(caps & V4L2_CAP_STREAMING))
      return {StatusCode::kInvalidArgument, path + " (" + n->info_.driver + ") does not support streaming I/O (mmap)"};

    // --- ENUM_FMT: the format must be one the node offers.
    const std::uint32_t want = fourcc_of(rq.format);
    std::string offered;
    bool found = false;
    for (std::uint32_t i = 0; i < 256; ++i) {
      v4l2_fmtdesc d{};
      d.index = i;
      d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      if (xioctl(fd, VIDIOC_ENUM_FMT, &d) != 0) break;
      if (d.pixelformat == want) found = true;
      offered += (offered.empty() ? "" : ", ") + fourcc_to_string(d.pixelformat);
    }
    if (!found)
      return {StatusCode::kInvalidArgument, "pixel format " + fourcc_to_string(want) + " (" + to_string(rq.format) +
                                                ") is not offered by " + path + " (" + n->info_.driver + "; it offers " +
                                                (offered.empty() ? std::string("none") : offered) + ")"};

    // --- S_FMT
    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f.fmt.pix.width = static_cast<std::uint32_t>(rq.width);
    f.fmt.pix.height = static_cast<std::uint32_t>(rq.height);
    f.fmt.pix.pixelformat = want;
    f.fmt.pix.field = V4L2_FIELD_NONE;
    if (xioctl(fd, VIDIOC_S_FMT, &f) != 0) return node_error(path, "VIDIOC_S_FMT", errno);
    const std::string asked = std::to_string(rq.width) + "x" + std::to_string(rq.height) + " " + fourcc_to_string(want);
    if (f.fmt.pix.pixelformat != want)
      return {StatusCode::kInvalidArgument, path + " does not take pixel format " + fourcc_to_string(want) +
                                                " (the driver chose " + fourcc_to_string(f.fmt.pix.pixelformat) + ")"};
    if (f.fmt.pix.width != static_cast<std::uint32_t>(rq.width) || f.fmt.pix.height != static_cast<std::uint32_t>(rq.height))
      return {StatusCode::kInvalidArgument, path + " does not offer " + asked + " (the driver proposes " +
                                                std::to_string(f.fmt.pix.width) + "x" + std::to_string(f.fmt.pix.height) + ")"};
    if (f.fmt.pix.field != V4L2_FIELD_NONE && f.fmt.pix.field != V4L2_FIELD_ANY)
      return {StatusCode::kInvalidArgument, path + " delivers interlaced fields (field " + std::to_string(f.fmt.pix.field) +
                                                "); only progressive frames are supported"};
    const std::uint32_t bpp = rq.format == PixelFormat::kYuyv ? 2 : 1;
    n->info_.fourcc = f.fmt.pix.pixelformat;
    n->info_.width = static_cast<int>(f.fmt.pix.width);
    n->info_.height = static_cast<int>(f.fmt.pix.height);
    n->info_.bytes_per_line = f.fmt.pix.bytesperline;
    n->info_.size_image = f.fmt.pix.sizeimage;
    if (rq.format != PixelFormat::kMjpeg) {
      if (n->info_.bytes_per_line == 0) n->info_.bytes_per_line = f.fmt.pix.width * bpp;
      if (n->info_.bytes_per_line < f.fmt.pix.width * bpp)
        return {StatusCode::kInternal, path + ": the driver reports bytesperline " + std::to_string(n->info_.bytes_per_line) +
                                           " < width x " + std::to_string(bpp)};
    }

    // --- S_PARM (frame rate), where the driver has it.
    v4l2_streamparm parm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(fd, VIDIOC_G_PARM, &parm) == 0) {
      n->info_.fps_settable = (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME) != 0;
      if (rq.fps > 0 && n->info_.fps_settable) {
        // timeperframe = 1 / fps as a fraction with a millisecond-fine denominator.
        parm.parm.capture.timeperframe.numerator = 1000;
        parm.parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(std::lround(rq.fps * 1000.0));
        if (xioctl(fd, VIDIOC_S_PARM, &parm) != 0) {
          const int e = errno;
          if (e == EBUSY) return node_error(path, "VIDIOC_S_PARM", e);
          // Not fatal: the driver keeps its own rate, which info() reports.
          xioctl(fd, VIDIOC_G_PARM, &parm);
        }
      }
      const auto& tpf = parm.parm.capture.timeperframe;
      if (tpf.numerator > 0 && tpf.denominator > 0) n->info_.fps = static_cast<double>(tpf.denominator) / tpf.numerator;
    }

    // --- REQBUFS + QUERYBUF + mmap + QBUF
    v4l2_requestbuffers rb{};
    rb.count = static_cast<std::uint32_t>(rq.buffers);
    rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    rb.memory = V4L2_MEMORY_MMAP;
    if (xioctl(fd, VIDIOC_REQBUFS, &rb) != 0) {
      const int e = errno;
      if (e == EINVAL) return {StatusCode::kInvalidArgument, path + " does not support mmap streaming (VIDIOC_REQBUFS: EINVAL)"};
      return node_error(path, "VIDIOC_REQBUFS", e);
    }
    if (rb.count < 2)
      return {StatusCode::kUnavailable, path + ": the driver granted " + std::to_string(rb.count) + " buffer(s), at least 2 are needed"};
    n->info_.buffers = static_cast<int>(rb.count);
    for (std::uint32_t i = 0; i < rb.count; ++i) {
      v4l2_buffer b{};
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = V4L2_MEMORY_MMAP;
      b.index = i;
      if (xioctl(fd, VIDIOC_QUERYBUF, &b) != 0) return node_error(path, "VIDIOC_QUERYBUF", errno);
      void* a = ::mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, b.m.offset);
      if (a == MAP_FAILED) return node_error(path, "mmap of a capture buffer", errno);
      n->maps_.push_back({a, b.length});
      if (rq.format != PixelFormat::kMjpeg && b.length < n->info_.bytes_per_line * f.fmt.pix.height)
        return {StatusCode::kInternal, path + ": buffer " + std::to_string(i) + " holds " + std::to_string(b.length) +
                                           " bytes, less than one frame"};
      if (xioctl(fd, VIDIOC_QBUF, &b) != 0) return node_error(path, "VIDIOC_QBUF", errno);
    }
    out = std::move(n);
    return Status::ok();
  }();
  return out;
}

V4l2Node::~V4l2Node() {
  if (fd_ >= 0 && streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    xioctl(fd_, VIDIOC_STREAMOFF, &type);
  }
  for (const Map& m : maps_) ::munmap(m.addr, m.length);
  if (fd_ >= 0) {
    // Release the buffers so the next opener may allocate its own (ignored if gone).
    v4l2_requestbuffers rb{};
    rb.count = 0;
    rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    rb.memory = V4L2_MEMORY_MMAP;
    if (!maps_.empty()) xioctl(fd_, VIDIOC_REQBUFS, &rb);
    ::close(fd_);
  }
}

Status V4l2Node::stream_on() {
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(fd_, VIDIOC_STREAMON, &type) != 0) return node_error(info_.path, "VIDIOC_STREAMON", errno);
  streaming_ = true;
  return Status::ok();
}

Status V4l2Node::dequeue(Buffer* out) {
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  if (xioctl(fd_, VIDIOC_DQBUF, &b) != 0) {
    const int e = errno;
    if (e == EAGAIN) return {StatusCode::kTimeout, info_.path + ": no frame ready"};
    if (e == ENODEV || e == EIO || e == ENXIO || e == EPIPE)
      return {StatusCode::kUnavailable, info_.path + ": VIDIOC_DQBUF: device removed or failed: " + errno_text(e)};
    return node_error(info_.path, "VIDIOC_DQBUF", e);
  }
  if (b.index >= maps_.size())
    return {StatusCode::kInternal, info_.path + ": VIDIOC_DQBUF returned buffer index " + std::to_string(b.index)};
  out->index = static_cast<int>(b.index);
  out->data = static_cast<const std::uint8_t*>(maps_[b.index].addr);
  out->bytes_used = b.bytesused > maps_[b.index].length ? static_cast<std::uint32_t>(maps_[b.index].length) : b.bytesused;
  out->flags = b.flags;
  out->timestamp_ns = static_cast<std::int64_t>(b.timestamp.tv_sec) * 1'000'000'000 +
                      static_cast<std::int64_t>(b.timestamp.tv_usec) * 1000;
  out->sequence = b.sequence;
  return Status::ok();
}

Status V4l2Node::requeue(int index) {
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  b.index = static_cast<std::uint32_t>(index);
  if (xioctl(fd_, VIDIOC_QBUF, &b) != 0) {
    const int e = errno;
    if (e == ENODEV || e == EIO || e == ENXIO)
      return {StatusCode::kUnavailable, info_.path + ": VIDIOC_QBUF: device removed or failed: " + errno_text(e)};
    return node_error(info_.path, "VIDIOC_QBUF", e);
  }
  return Status::ok();
}

}  // namespace depthcue::capture::v4l2
