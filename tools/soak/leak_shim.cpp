// depthcue_soak_leak_shim: a leak planted in depthcued, to show that the soak's rule
// sees one (docs/BENCHMARKS.md, "Soak"). LD_PRELOADed into the device under test
// (depthcue-soak --daemon-preload), it wraps accept() and accept4(): every
// connection accepted also leaves one duplicate of its socket open and
// DEPTHCUE_LEAK_KIB (default 256) KiB of touched heap behind, never freed.
// Nothing else changes. Not for anything but that demonstration.
#include <dlfcn.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>

namespace {

// Where the leaked blocks go: a pointer the compiler cannot prove unused (an
// allocation nobody reads may be taken out altogether).
void* volatile g_last_leak = nullptr;

void leak(int fd) {
  if (fd < 0) return;
  (void)::dup(fd);
  static const long kib = [] {
    const char* v = std::getenv("DEPTHCUE_LEAK_KIB");
    return v ? std::atol(v) : 256L;
  }();
  if (kib <= 0) return;
  void* p = std::malloc(static_cast<std::size_t>(kib) * 1024);
  if (!p) return;
  std::memset(p, 0x5a, static_cast<std::size_t>(kib) * 1024);  // resident, not just reserved
  g_last_leak = p;
}

}  // namespace

extern "C" int accept(int s, sockaddr* addr, socklen_t* len) {
  using Fn = int (*)(int, sockaddr*, socklen_t*);
  static const Fn real = reinterpret_cast<Fn>(::dlsym(RTLD_NEXT, "accept"));
  const int fd = real(s, addr, len);
  leak(fd);
  return fd;
}

extern "C" int accept4(int s, sockaddr* addr, socklen_t* len, int flags) {
  using Fn = int (*)(int, sockaddr*, socklen_t*, int);
  static const Fn real = reinterpret_cast<Fn>(::dlsym(RTLD_NEXT, "accept4"));
  const int fd = real(s, addr, len, flags);
  leak(fd);
  return fd;
}
