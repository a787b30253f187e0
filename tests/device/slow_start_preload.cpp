/* A library for LD_PRELOAD whose initialiser stands for a slow library start:
 * it writes the file named by DEPTHCUE_SLOW_START_MARK (the test then knows the
 * process is inside the library initialisers) and sleeps DEPTHCUE_SLOW_START_MS.
 * The daemon test sends SIGTERM in that window. */
#include <fcntl.h>
#include <time.h>
#include <unistd.h>

#include <cstdlib>

__attribute__((constructor)) static void slow_start() {
  const char* mark = std::getenv("DEPTHCUE_SLOW_START_MARK");
  const char* ms = std::getenv("DEPTHCUE_SLOW_START_MS");
  if (!mark || !ms) return;
  const int fd = open(mark, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd >= 0) close(fd);
  const long n = std::atol(ms);
  timespec t{static_cast<time_t>(n / 1000), (n % 1000) * 1000000L};
  while (nanosleep(&t, &t) != 0) {
  }
}
