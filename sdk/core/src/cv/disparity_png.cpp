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
    samples_to_stored(g.samples.cview(), stored);
    return Status::ok();
  }
  Status encode(ImageView<const float> stored, int bits, std::vector<std::uint8_t>* bytes) const override {
    if (bits == 8) return encode_image("x.png", stored_to_samples8(stored).cview(), bytes);
    return encode_image16("x.png", stored_to_samples16(stored).cview(), bytes);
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
