// A ByteStream over a fixed byte string, for framing tests: reads hand out at
// most `chunk` bytes at a time (to exercise reassembly), then end of stream.
#pragma once

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "depthcue/protocol/byte_stream.h"

namespace depthcue::protocol::testing {

class MemoryStream final : public ByteStream {
 public:
  explicit MemoryStream(std::vector<std::uint8_t> in, std::size_t chunk = 3) : in_(std::move(in)), chunk_(chunk) {}
  Status read_some(void* buf, std::size_t size, std::chrono::milliseconds, std::size_t* got) override {
    const std::size_t n = std::min({size, chunk_, in_.size() - pos_});
    if (n > 0) std::memcpy(buf, in_.data() + pos_, n);  // an empty vector's data() may be null
    pos_ += n;
    *got = n;
    return Status::ok();
  }
  Status write_all(const ConstBuffer* b, int count, std::chrono::milliseconds) override {
    for (int i = 0; i < count; ++i) {
      const auto* p = static_cast<const std::uint8_t*>(b[i].data);
      out.insert(out.end(), p, p + b[i].size);
    }
    return Status::ok();
  }
  bool wait_writable(std::chrono::milliseconds) override { return true; }
  void shutdown() override {}
  std::string peer() const override { return "memory"; }
  std::vector<std::uint8_t> out;

 private:
  std::vector<std::uint8_t> in_;
  std::size_t pos_ = 0;
  std::size_t chunk_;
};

}  // namespace depthcue::protocol::testing
