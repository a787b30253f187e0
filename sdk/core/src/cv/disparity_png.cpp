// Grey PNG disparity files. See depthcue/io/cv/disparity_png.h.
#include "depthcue/io/cv/disparity_png.h"

#include "depthcue/io/cv/image_file.h"

namespace depthcue::io {
namespace {

class PngDisparity final : public DisparityFormat {
 public:
  const char* name() const override { return "PNG"; }
  std::vector<std::string> extensions() const override { return {".png"}; }
  bool integer_samples() const override { return true; }
  double default_missing() const override { return 0.0; }
  Status decode(const std::vector<std::uint8_t>& bytes, const std::string& name,
                ImageF* stored) const override {
    GreyImage g;
    if (Status s = decode_grey(bytes, name, &g); !s) return s;
    stored->resize(g.samples.width(), g.samples.height(), 1);
    for (int y = 0; y < stored->height(); ++y) {
      const std::uint16_t* s = g.samples.row(y);
      float* d = stored->row(y);
      for (int x = 0; x < stored->width(); ++x) d[x] = s[x];
    }
    return Status::ok();
  }
  Status encode(ImageView<const float> stored, int bits, std::vector<std::uint8_t>* bytes) const override {
    if (bits == 8) {
      ImageU8 img(stored.width, stored.height, 1);
      for (int y = 0; y < stored.height; ++y)
        for (int x = 0; x < stored.width; ++x) img.at(x, y) = static_cast<std::uint8_t>(stored.at(x, y));
      return encode_image("x.png", img.cview(), bytes);
    }
    Image<std::uint16_t> img(stored.width, stored.height, 1);
    for (int y = 0; y < stored.height; ++y)
      for (int x = 0; x < stored.width; ++x) img.at(x, y) = static_cast<std::uint16_t>(stored.at(x, y));
    return encode_image16("x.png", img.cview(), bytes);
  }
};

}  // namespace

std::shared_ptr<const DisparityFormat> png_disparity_format() { return std::make_shared<PngDisparity>(); }

DisparityFiles cv_disparity_files() {
  DisparityFiles f;
  f.add(png_disparity_format());
  return f;
}

}  // namespace depthcue::io
