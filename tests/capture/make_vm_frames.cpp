// Build step of the VM test: converts the Middlebury 2003 views it uses
// (tests/data/middlebury2003/{cones,teddy}/{im2,im6}.png) to binary PPM, cropped to
// the test's size, so that the test binary inside the VM reads them with depthcue's
// own PNM reader and need not load OpenCV (141 shared libraries, 179 MB, over 9p
// under emulation: many seconds).
//   depthcue_capture_vm_frames DATA_DIR OUT_DIR WIDTH HEIGHT
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "depthcue/io/cv/image_file.h"
#include "depthcue/io/pnm.h"

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s DATA_DIR OUT_DIR WIDTH HEIGHT\n", argv[0]);
    return 2;
  }
  const std::string data = argv[1], out = argv[2];
  const int w = std::atoi(argv[3]), h = std::atoi(argv[4]);
  for (const char* scene : {"cones", "teddy"}) {
    for (const char* view : {"im2", "im6"}) {
      const std::string in = data + "/middlebury2003/" + scene + "/" + view + ".png";
      depthcue::ImageU8 rgb;
      depthcue::Status s = depthcue::io::read_rgb8(in, &rgb);
      if (!s.is_ok()) {
        std::fprintf(stderr, "%s\n", s.to_string().c_str());
        return 1;
      }
      if (rgb.width() < w || rgb.height() < h) {
        std::fprintf(stderr, "%s is %dx%d, smaller than %dx%d\n", in.c_str(), rgb.width(), rgb.height(), w, h);
        return 1;
      }
      depthcue::ImageU8 crop(w, h, 3);
      for (int y = 0; y < h; ++y) std::memcpy(crop.row(y), rgb.row(y), static_cast<std::size_t>(w) * 3);
      const std::string path = out + "/" + scene + "_" + view + ".ppm";
      s = depthcue::io::write_pnm(path, crop.cview());
      if (!s.is_ok()) {
        std::fprintf(stderr, "%s\n", s.to_string().c_str());
        return 1;
      }
    }
  }
  return 0;
}
