#include "vm_test_util.h"

#include <dirent.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "depthcue/io/pnm.h"

namespace depthcue::capture::v4l2::testing {

std::vector<std::string> nodes_of_driver(const std::string& driver) {
  std::vector<std::pair<int, std::string>> found;
  DIR* d = opendir("/dev");
  if (!d) return {};
  while (dirent* e = readdir(d)) {
    if (std::strncmp(e->d_name, "video", 5) != 0) continue;
    const std::string path = std::string("/dev/") + e->d_name;
    const int fd = open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) continue;
    v4l2_capability cap{};
    if (ioctl(fd, VIDIOC_QUERYCAP, &cap) == 0 && driver == reinterpret_cast<const char*>(cap.driver))
      found.emplace_back(std::atoi(e->d_name + 5), path);
    close(fd);
  }
  closedir(d);
  std::sort(found.begin(), found.end());
  std::vector<std::string> out;
  for (auto& f : found) out.push_back(f.second);
  return out;
}

bool wait_capture_ready(const std::string& path, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  do {
    const int fd = open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd >= 0) {
      v4l2_capability cap{};
      const bool ok = ioctl(fd, VIDIOC_QUERYCAP, &cap) == 0 && (cap.device_caps & V4L2_CAP_VIDEO_CAPTURE);
      close(fd);
      if (ok) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  } while (std::chrono::steady_clock::now() < until);
  return false;
}

PacedWriter::PacedWriter(std::vector<WriterOutput> outputs, double fps,
                         std::function<bool(int, std::uint64_t)> skip)
    : outputs_(std::move(outputs)), fps_(fps), skip_(std::move(skip)) {}

PacedWriter::~PacedWriter() { stop(); }

namespace {
constexpr int kWriterBuffers = 4;
int xioctl(int fd, unsigned long rq, void* arg) {
  int r;
  do {
    r = ioctl(fd, rq, arg);
  } while (r < 0 && errno == EINTR);
  return r;
}
}  // namespace

Status PacedWriter::start() {
  stop();
  for (const WriterOutput& o : outputs_) {
    auto fail = [&](const std::string& what) {
      const std::string e = std::strerror(errno);
      stop();
      return Status(StatusCode::kInternal, "writer: " + what + " on " + o.path + ": " + e);
    };
    const int fd = open(o.path.c_str(), O_RDWR | O_CLOEXEC);
    if (fd < 0) return fail("open");
    fds_.push_back(fd);
    maps_.emplace_back();
    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
    f.fmt.pix.width = static_cast<std::uint32_t>(o.width);
    f.fmt.pix.height = static_cast<std::uint32_t>(o.height);
    f.fmt.pix.pixelformat = o.fourcc;
    f.fmt.pix.field = V4L2_FIELD_NONE;
    if (xioctl(fd, VIDIOC_S_FMT, &f) != 0) return fail("VIDIOC_S_FMT");
    if (f.fmt.pix.width != static_cast<std::uint32_t>(o.width) || f.fmt.pix.height != static_cast<std::uint32_t>(o.height) ||
        f.fmt.pix.pixelformat != o.fourcc) {
      stop();
      return {StatusCode::kInternal, "writer: " + o.path + " did not take the format"};
    }
    v4l2_requestbuffers rb{};
    rb.count = kWriterBuffers;
    rb.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
    rb.memory = V4L2_MEMORY_MMAP;
    if (xioctl(fd, VIDIOC_REQBUFS, &rb) != 0 || rb.count < 2) return fail("VIDIOC_REQBUFS");
    for (std::uint32_t i = 0; i < rb.count; ++i) {
      v4l2_buffer b{};
      b.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
      b.memory = V4L2_MEMORY_MMAP;
      b.index = i;
      if (xioctl(fd, VIDIOC_QUERYBUF, &b) != 0) return fail("VIDIOC_QUERYBUF");
      void* a = mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, b.m.offset);
      if (a == MAP_FAILED) return fail("mmap");
      maps_.back().push_back({a, b.length});
      for (const auto& fr : o.frames)
        if (fr.size() > b.length) {
          stop();
          return {StatusCode::kInternal, "writer: a frame is larger than the buffers of " + o.path};
        }
    }
    int type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
    if (xioctl(fd, VIDIOC_STREAMON, &type) != 0) return fail("VIDIOC_STREAMON");
  }
  error_.clear();
  running_.store(true);
  thread_ = std::thread([this] { run(); });
  return Status::ok();
}

void PacedWriter::stop() {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
  for (std::size_t i = 0; i < fds_.size(); ++i) {
    int type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
    xioctl(fds_[i], VIDIOC_STREAMOFF, &type);
    if (i < maps_.size())
      for (const Map& m : maps_[i]) munmap(m.addr, m.length);
    close(fds_[i]);
  }
  fds_.clear();
  maps_.clear();
}

std::vector<std::uint8_t> PacedWriter::expected(int output, std::uint64_t tick) const {
  const WriterOutput& o = outputs_[static_cast<std::size_t>(output)];
  std::vector<std::uint8_t> b = o.frames[tick % o.frames.size()];
  if (o.stamp)
    for (int i = 0; i < 8; ++i) b[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(tick >> (8 * i));
  return b;
}

void PacedWriter::run() {
  using Clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / fps_));
  auto t = Clock::now();
  std::vector<std::uint64_t> written(outputs_.size(), 0);
  while (running_.load()) {
    const std::uint64_t k = tick_.load();
    for (std::size_t i = 0; i < outputs_.size(); ++i) {
      if (skip_ && skip_(static_cast<int>(i), k)) continue;
      const std::vector<std::uint8_t> bytes = expected(static_cast<int>(i), k);
      v4l2_buffer b{};
      b.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
      b.memory = V4L2_MEMORY_MMAP;
      // Round robin over the buffers, without VIDIOC_DQBUF: v4l2loopback 0.12's output
      // DQBUF hands back the buffer queued last (the one a reader is about to read), so
      // recycling through it would overwrite frames while they are read. Its QBUF takes
      // any buffer at any time; the one rewritten here was queued 4 frames ago.
      b.index = static_cast<std::uint32_t>(written[i] % maps_[i].size());
      std::memcpy(maps_[i][b.index].addr, bytes.data(), bytes.size());
      b.bytesused = static_cast<std::uint32_t>(bytes.size());
      b.field = V4L2_FIELD_NONE;
      b.timestamp = {0, 0};  // v4l2loopback stamps it (CLOCK_MONOTONIC)
      if (xioctl(fds_[i], VIDIOC_QBUF, &b) != 0) error_ = std::string("VIDIOC_QBUF: ") + std::strerror(errno);
      ++written[i];
    }
    tick_.store(k + 1);
    // Like a camera, never catch up in a burst after a stall (the emulated machine
    // stalls now and then): the next frame comes at least half a period later, so
    // frames of different ticks are never closer than the pairing tolerance.
    t = std::max(t + period, Clock::now() + period / 2);
    std::this_thread::sleep_until(t);
  }
}

std::uint64_t stamp_of(const std::uint8_t* bytes) {
  std::uint64_t k = 0;
  for (int i = 0; i < 8; ++i) k |= static_cast<std::uint64_t>(bytes[i]) << (8 * i);
  return k;
}

ImageU8 load_rgb(const std::string& scene, const std::string& view, int w, int h) {
  const std::string path = std::string(DEPTHCUE_VM_FRAMES_DIR) + "/" + scene + "_" + view + ".ppm";
  io::PnmImage pnm;
  Status s = io::read_pnm(path, &pnm);
  if (!s.is_ok()) throw Error(s);
  if (pnm.channels() != 3 || pnm.is_16bit() || pnm.pixels.width() != w || pnm.pixels.height() != h)
    throw Error(StatusCode::kBadFormat, path + " is not an 8-bit " + std::to_string(w) + "x" + std::to_string(h) + " PPM");
  ImageU8 out(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < 3 * w; ++x) out.row(y)[x] = static_cast<std::uint8_t>(pnm.pixels.row(y)[x]);
  return out;
}

ImageU8 crop(const ImageU8& image, int w, int h) {
  if (w > image.width() || h > image.height()) throw Error(StatusCode::kInvalidArgument, "crop larger than the image");
  ImageU8 out(w, h, image.channels());
  for (int y = 0; y < h; ++y)
    std::memcpy(out.row(y), image.row(y), static_cast<std::size_t>(w) * image.channels());
  return out;
}

namespace {
std::uint8_t clamp8(double v) { return static_cast<std::uint8_t>(std::lround(std::min(255.0, std::max(0.0, v)))); }
}  // namespace

std::vector<std::uint8_t> to_grey(const ImageU8& rgb) {
  std::vector<std::uint8_t> out;
  out.reserve(static_cast<std::size_t>(rgb.width()) * rgb.height());
  for (int y = 0; y < rgb.height(); ++y)
    for (int x = 0; x < rgb.width(); ++x)
      out.push_back(clamp8(0.299 * rgb.at(x, y, 0) + 0.587 * rgb.at(x, y, 1) + 0.114 * rgb.at(x, y, 2)));
  return out;
}

std::vector<std::uint8_t> to_yuyv(const ImageU8& rgb) {
  std::vector<std::uint8_t> out;
  out.reserve(static_cast<std::size_t>(rgb.width()) * rgb.height() * 2);
  for (int y = 0; y < rgb.height(); ++y)
    for (int x = 0; x + 1 < rgb.width(); x += 2) {
      double yy[2], u = 0, v = 0;
      for (int i = 0; i < 2; ++i) {
        const double r = rgb.at(x + i, y, 0), g = rgb.at(x + i, y, 1), b = rgb.at(x + i, y, 2);
        yy[i] = 16 + (65.481 * r + 128.553 * g + 24.966 * b) / 255.0;
        u += 0.5 * (128 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255.0);
        v += 0.5 * (128 + (112.0 * r - 93.786 * g - 18.214 * b) / 255.0);
      }
      out.push_back(clamp8(yy[0]));
      out.push_back(clamp8(u));
      out.push_back(clamp8(yy[1]));
      out.push_back(clamp8(v));
    }
  return out;
}

ImageU8 side_by_side(const ImageU8& a, const ImageU8& b) {
  ImageU8 out(a.width() + b.width(), a.height(), a.channels());
  for (int y = 0; y < a.height(); ++y) {
    std::memcpy(out.row(y), a.row(y), static_cast<std::size_t>(a.width()) * a.channels());
    std::memcpy(out.row(y) + static_cast<std::ptrdiff_t>(a.width()) * a.channels(), b.row(y),
                static_cast<std::size_t>(b.width()) * b.channels());
  }
  return out;
}

std::vector<std::uint8_t> packed(ImageView<const std::uint8_t> v) {
  std::vector<std::uint8_t> out;
  const std::size_t row = static_cast<std::size_t>(v.width) * v.channels;
  out.reserve(row * v.height);
  for (int y = 0; y < v.height; ++y) out.insert(out.end(), v.row(y), v.row(y) + row);
  return out;
}

double psnr(ImageView<const std::uint8_t> a, ImageView<const std::uint8_t> b) {
  double se = 0;
  std::size_t n = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width * a.channels; ++x, ++n) {
      const double d = static_cast<double>(a.row(y)[x]) - b.row(y)[x];
      se += d * d;
    }
  if (se == 0) return 99.0;
  return 10.0 * std::log10(255.0 * 255.0 * static_cast<double>(n) / se);
}

}  // namespace depthcue::capture::v4l2::testing
