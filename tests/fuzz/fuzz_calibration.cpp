// The calibration file readers: read_calibration_file (sdk/stereo
// calibration_file.h: format detection, KITTI calib_cam_to_cam.txt, Middlebury
// calib.txt) on a file with the input's bytes, and the pipeline's Middlebury
// reader (sdk/core io/middlebury_calib.h). OpenCV FileStorage files are OpenCV's
// parser, not ours: this program does not link it, so they are refused as
// unavailable. Input: the file's bytes.
//
// Beyond "no crash": an accepted calibration passes stereo::validate.
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "depthcue/io/middlebury_calib.h"
#include "depthcue/stereo/calibration_file.h"
#include "fuzz_check.h"

namespace {

// One in-memory file for every input (no disk writes): /proc/self/fd/N of a memfd.
int memory_file() {
  static const int fd = [] {
    const int f = ::memfd_create("fuzz_calibration", MFD_CLOEXEC);
    if (f < 0) {
      std::perror("memfd_create");
      std::abort();
    }
    return f;
  }();
  return fd;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  depthcue::io::MiddleburyCalib mc;
  if (depthcue::io::parse_middlebury_calib(text, "calib.txt", &mc).is_ok())
    DEPTHCUE_FUZZ_CHECK(mc.focal_length_px > 0 && mc.baseline_m > 0, "focal length and baseline positive");

  const int fd = memory_file();
  DEPTHCUE_FUZZ_CHECK(::ftruncate(fd, 0) == 0, "truncate the memory file");
  for (std::size_t done = 0; done < size;) {
    const ssize_t n = ::pwrite(fd, data + done, size - done, static_cast<off_t>(done));
    DEPTHCUE_FUZZ_CHECK(n > 0, "write the memory file");
    done += static_cast<std::size_t>(n);
  }
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  depthcue::stereo::StereoCalibration c;
  if (depthcue::stereo::read_calibration_file(path, &c).is_ok()) {
    const depthcue::Status v = depthcue::stereo::validate(c);
    DEPTHCUE_FUZZ_CHECK(v.is_ok(), "an accepted calibration validates: " + v.message());
  }
  return 0;
}
