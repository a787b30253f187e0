#include "depthcue/io/image_limits.h"

namespace depthcue::io {

Status check_image_size(const std::string& path, const char* what, std::int64_t width,
                        std::int64_t height) {
  if (width < 1 || height < 1 || width > kMaxImageSide || height > kMaxImageSide ||
      width * height > kMaxImagePixels) {
    return {StatusCode::kBadFormat,
            path + ": " + what + " size " + std::to_string(width) + "x" + std::to_string(height) +
                " is out of range (each side 1.." + std::to_string(kMaxImageSide) + ", at most " +
                std::to_string(kMaxImagePixels) + " pixels)"};
  }
  return Status::ok();
}

}  // namespace depthcue::io
