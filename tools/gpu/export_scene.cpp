// depthcue-export-scene: turns a Middlebury scene (PNG left view + 8/16-bit PNG
// ground-truth disparity) into the pipeline's input files for the GPU machine,
// which has no PNG decoder: the left view as binary PPM (P6, 8-bit) and the
// disparity in px as PFM, with every unknown ground-truth pixel (0) written as
// the pipeline's missing value, -1.
//
//   depthcue-export-scene LEFT.png DISP.png SCALE OUT_DIR
//
// SCALE: the dataset's disparity scale (d = value / SCALE; 4 for Middlebury 2003).
// Writes OUT_DIR/left.ppm and OUT_DIR/disparity.pfm (OUT_DIR must exist).
#include <cstdio>
#include <cstdlib>
#include <string>

#include "depthcue/image.h"
#include "depthcue/io/cv/image_file.h"
#include "depthcue/io/pfm.h"
#include "depthcue/io/pnm.h"
#include "depthcue/pixel_formulas.h"

int main(int argc, char** argv) {
  using namespace depthcue;
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s LEFT.png DISP.png SCALE OUT_DIR\n", argv[0]);
    return 2;
  }
  char* end = nullptr;
  const double scale = std::strtod(argv[3], &end);
  if (end == argv[3] || *end != '\0' || !(scale > 0.0)) {
    std::fprintf(stderr, "error: SCALE = '%s' must be a positive number\n", argv[3]);
    return 2;
  }
  ImageU8 rgb;
  if (Status s = io::read_rgb8(argv[1], &rgb); !s) {
    std::fprintf(stderr, "error: %s\n", s.to_string().c_str());
    return 1;
  }
  io::GreyImage gt;
  if (Status s = io::read_grey(argv[2], &gt); !s) {
    std::fprintf(stderr, "error: %s\n", s.to_string().c_str());
    return 1;
  }
  if (gt.samples.width() != rgb.width() || gt.samples.height() != rgb.height()) {
    std::fprintf(stderr, "error: %s is %dx%d but %s is %dx%d\n", argv[2], gt.samples.width(),
                 gt.samples.height(), argv[1], rgb.width(), rgb.height());
    return 1;
  }
  ImageF disp(rgb.width(), rgb.height());
  long long missing = 0;
  for (int y = 0; y < disp.height(); ++y)
    for (int x = 0; x < disp.width(); ++x) {
      const unsigned v = gt.samples.at(x, y);
      disp.at(x, y) = v == 0 ? px::kMissing : static_cast<float>(v / scale);
      missing += v == 0;
    }
  const std::string out = argv[4];
  if (Status s = io::write_pnm(out + "/left.ppm", rgb.cview()); !s) {
    std::fprintf(stderr, "error: %s\n", s.to_string().c_str());
    return 1;
  }
  if (Status s = io::write_pfm(out + "/disparity.pfm", disp.cview()); !s) {
    std::fprintf(stderr, "error: %s\n", s.to_string().c_str());
    return 1;
  }
  std::printf("%s: %dx%d, %lld of %lld disparities missing\n", out.c_str(), rgb.width(), rgb.height(), missing,
              static_cast<long long>(rgb.width()) * rgb.height());
  return 0;
}
