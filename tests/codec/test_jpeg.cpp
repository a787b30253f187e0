// Tests of depthcue::codec::JpegEncoder / JpegDecoder (TurboJPEG).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "depthcue/codec/jpeg.h"

namespace depthcue::codec {
namespace {

// A deterministic photo-like test image: smooth colour gradients, a few hard edges
// and mild texture, so that JPEG at quality 90 behaves as on camera frames.
ImageU8 make_test_image(int w, int h, int channels) {
  ImageU8 img(w, h, channels);
  std::uint32_t state = 12345u;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      state = state * 1664525u + 1013904223u;
      const int noise = static_cast<int>((state >> 24) & 7u) - 4;  // [-4, 3]
      const bool block = ((x / 37) + (y / 29)) % 5 == 0;            // hard edges
      const double fx = static_cast<double>(x) / w, fy = static_cast<double>(y) / h;
      const int base[3] = {static_cast<int>(40 + 170 * fx), static_cast<int>(60 + 150 * fy),
                           static_cast<int>(120 + 90 * std::sin(6.0 * fx + 3.0 * fy))};
      for (int c = 0; c < channels; ++c) {
        int v = base[c] + noise + (block ? 40 : 0);
        img.at(x, y, c) = static_cast<std::uint8_t>(v < 0 ? 0 : v > 255 ? 255 : v);
      }
    }
  }
  return img;
}

double psnr(ImageView<const std::uint8_t> a, ImageView<const std::uint8_t> b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.channels, b.channels);
  double se = 0.0;
  for (int y = 0; y < a.height; ++y)
    for (int i = 0; i < a.width * a.channels; ++i) {
      const double d = static_cast<double>(a.row(y)[i]) - b.row(y)[i];
      se += d * d;
    }
  const double mse = se / (static_cast<double>(a.width) * a.height * a.channels);
  return mse == 0.0 ? 99.0 : 10.0 * std::log10(255.0 * 255.0 / mse);
}

// On this image libjpeg-turbo 2.1 measures 41.4 dB (RGB, q90, 4:2:0) and 42.0 dB
// (grey, q90); q40 gives 36.9 / 38.2 dB. 38 dB keeps a 3 dB margin for other
// libjpeg-turbo versions, fails an encoder that ignores the quality (q40-like
// output) and fails anything structurally wrong (swapped channels, wrong stride or
// pixel format: all far below 20 dB).
constexpr double kMinPsnrQ90 = 38.0;

TEST(Jpeg, RgbRoundTripAboveBound) {
  const ImageU8 img = make_test_image(640, 480, 3);
  JpegEncoder enc;
  JpegDecoder dec;
  std::vector<std::uint8_t> jpeg;
  ASSERT_TRUE(enc.encode(img.view(), 90, jpeg).is_ok());
  ASSERT_GT(jpeg.size(), 100u);
  EXPECT_EQ(jpeg[0], 0xFF);
  EXPECT_EQ(jpeg[1], 0xD8);  // SOI
  ImageU8 back;
  const Status st = dec.decode(jpeg.data(), jpeg.size(), 3, back);
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  ASSERT_EQ(back.width(), 640);
  ASSERT_EQ(back.height(), 480);
  ASSERT_EQ(back.channels(), 3);
  EXPECT_GT(psnr(img.view(), back.view()), kMinPsnrQ90);
}

TEST(Jpeg, GreyRoundTripAndQualityOrdering) {
  const ImageU8 img = make_test_image(333, 251, 1);  // odd size: partial MCUs
  JpegEncoder enc;
  JpegDecoder dec;
  std::vector<std::uint8_t> lo, hi;
  ASSERT_TRUE(enc.encode(img.view(), 40, lo).is_ok());
  ASSERT_TRUE(enc.encode(img.view(), 95, hi).is_ok());
  EXPECT_LT(lo.size(), hi.size());
  ImageU8 back_lo, back_hi;
  ASSERT_TRUE(dec.decode(lo.data(), lo.size(), 1, back_lo).is_ok());
  ASSERT_TRUE(dec.decode(hi.data(), hi.size(), 1, back_hi).is_ok());
  ASSERT_EQ(back_hi.width(), 333);
  ASSERT_EQ(back_hi.height(), 251);
  const double p_lo = psnr(img.view(), back_lo.view());
  const double p_hi = psnr(img.view(), back_hi.view());
  EXPECT_GT(p_hi, p_lo);
  EXPECT_GT(p_hi, kMinPsnrQ90);
}

TEST(Jpeg, Subsampling444BeatsOrMatches420) {
  const ImageU8 img = make_test_image(256, 192, 3);
  JpegEncoder enc;
  JpegDecoder dec;
  std::vector<std::uint8_t> a, b;
  ASSERT_TRUE(enc.encode(img.view(), 90, a, ChromaSubsampling::k420).is_ok());
  ASSERT_TRUE(enc.encode(img.view(), 90, b, ChromaSubsampling::k444).is_ok());
  ImageU8 da, db;
  ASSERT_TRUE(dec.decode(a.data(), a.size(), 3, da).is_ok());
  ASSERT_TRUE(dec.decode(b.data(), b.size(), 3, db).is_ok());
  EXPECT_GE(psnr(img.view(), db.view()), psnr(img.view(), da.view()));
  EXPECT_GT(b.size(), a.size());
}

TEST(Jpeg, StridedSubViewEncodesOnlyTheView) {
  const ImageU8 img = make_test_image(300, 200, 3);
  // A 101x77 window at (13, 21): stride is the parent's (padded) stride.
  ImageView<const std::uint8_t> sub(img.row(21) + 13 * 3, 101, 77, 3, img.stride());
  JpegEncoder enc;
  JpegDecoder dec;
  std::vector<std::uint8_t> jpeg;
  ASSERT_TRUE(enc.encode(sub, 92, jpeg).is_ok());
  ImageU8 back;
  ASSERT_TRUE(dec.decode(jpeg.data(), jpeg.size(), 3, back).is_ok());
  ASSERT_EQ(back.width(), 101);
  ASSERT_EQ(back.height(), 77);
  EXPECT_GT(psnr(sub, back.view()), kMinPsnrQ90);
}

TEST(Jpeg, ColourStreamDecodesToGreyAndBack) {
  const ImageU8 img = make_test_image(128, 96, 3);
  JpegEncoder enc;
  JpegDecoder dec;
  std::vector<std::uint8_t> jpeg;
  ASSERT_TRUE(enc.encode(img.view(), 90, jpeg).is_ok());
  ImageU8 grey;
  ASSERT_TRUE(dec.decode(jpeg.data(), jpeg.size(), 1, grey).is_ok());
  EXPECT_EQ(grey.channels(), 1);
  EXPECT_EQ(grey.width(), 128);
  // Luma of the decoded grey image against BT.601 luma of the source.
  double se = 0.0;
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 128; ++x) {
      const double l = 0.299 * img.at(x, y, 0) + 0.587 * img.at(x, y, 1) + 0.114 * img.at(x, y, 2);
      const double d = l - grey.at(x, y);
      se += d * d;
    }
  EXPECT_LT(std::sqrt(se / (128.0 * 96.0)), 4.0);
}

TEST(Jpeg, BuffersAreReused) {
  const ImageU8 img = make_test_image(320, 240, 3);
  JpegEncoder enc;
  JpegDecoder dec;
  std::vector<std::uint8_t> jpeg;
  ASSERT_TRUE(enc.encode(img.view(), 90, jpeg).is_ok());
  jpeg.reserve(jpeg.size() * 2);  // headroom: a second frame may be slightly larger
  const std::uint8_t* first = jpeg.data();
  ASSERT_TRUE(enc.encode(img.view(), 90, jpeg).is_ok());
  EXPECT_EQ(jpeg.data(), first) << "the output vector was reallocated";

  ImageU8 back;
  ASSERT_TRUE(dec.decode(jpeg.data(), jpeg.size(), 3, back).is_ok());
  const std::uint8_t* pixels = back.data();
  ASSERT_TRUE(dec.decode(jpeg.data(), jpeg.size(), 3, back).is_ok());
  EXPECT_EQ(back.data(), pixels) << "the decoded image was reallocated";
}

TEST(Jpeg, EncodeRejectsBadArguments) {
  JpegEncoder enc;
  std::vector<std::uint8_t> out{1, 2, 3};
  const ImageU8 rgb = make_test_image(16, 16, 3);
  Status st = enc.encode(rgb.view(), 0, out);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("quality"), std::string::npos) << st.message();
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(enc.encode(rgb.view(), 101, out).code(), StatusCode::kInvalidArgument);

  ImageU8 two(16, 16, 2);
  two.fill(0);
  st = enc.encode(two.view(), 90, out);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("image.channels"), std::string::npos) << st.message();

  st = enc.encode(ImageView<const std::uint8_t>(), 90, out);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("empty"), std::string::npos) << st.message();
}

class JpegCorrupt : public ::testing::Test {
 protected:
  void SetUp() override {
    const ImageU8 img = make_test_image(160, 120, 3);
    ASSERT_TRUE(enc_.encode(img.view(), 85, good_).is_ok());
  }
  // Decodes into an image that held a previous picture: an error must leave it empty.
  Status decode_into_used(const std::vector<std::uint8_t>& bytes, ImageU8& out) {
    const Status pre = dec_.decode(good_.data(), good_.size(), 3, out);
    EXPECT_TRUE(pre.is_ok()) << pre.to_string();
    return dec_.decode(bytes.data(), bytes.size(), 3, out);
  }
  JpegEncoder enc_;
  JpegDecoder dec_;
  std::vector<std::uint8_t> good_;
};

TEST_F(JpegCorrupt, TruncatedStreamsAreBadFormat) {
  for (int eighth = 1; eighth < 8; ++eighth) {
    std::vector<std::uint8_t> cut(good_.begin(), good_.begin() + good_.size() * eighth / 8);
    ImageU8 out;
    const Status st = decode_into_used(cut, out);
    EXPECT_EQ(st.code(), StatusCode::kBadFormat) << eighth << "/8: " << st.to_string();
    EXPECT_TRUE(out.empty()) << eighth << "/8";
  }
  // Only the end-of-image marker missing.
  std::vector<std::uint8_t> no_eoi(good_.begin(), good_.end() - 2);
  ImageU8 out;
  EXPECT_EQ(decode_into_used(no_eoi, out).code(), StatusCode::kBadFormat);
}

TEST_F(JpegCorrupt, GarbageAndDamagedHeadersAreBadFormat) {
  std::vector<std::uint8_t> garbage(4096);
  std::uint32_t s = 7u;
  for (auto& b : garbage) {
    s = s * 1103515245u + 12345u;
    b = static_cast<std::uint8_t>(s >> 16);
  }
  ImageU8 out;
  EXPECT_EQ(decode_into_used(garbage, out).code(), StatusCode::kBadFormat);
  EXPECT_TRUE(out.empty());

  std::vector<std::uint8_t> no_soi = good_;
  no_soi[1] = 0x00;  // SOI marker destroyed
  EXPECT_EQ(decode_into_used(no_soi, out).code(), StatusCode::kBadFormat);

  // Destroy the start-of-scan marker: the header parses, the scan cannot be found.
  std::vector<std::uint8_t> no_sos = good_;
  bool found = false;
  for (std::size_t i = 2; i + 1 < no_sos.size(); ++i)
    if (no_sos[i] == 0xFF && no_sos[i + 1] == 0xDA) {
      no_sos[i + 1] = 0x01;
      found = true;
      break;
    }
  ASSERT_TRUE(found);
  EXPECT_EQ(decode_into_used(no_sos, out).code(), StatusCode::kBadFormat);
  EXPECT_TRUE(out.empty());
}

// Writes a declared size into the SOF0 / SOF2 segment of a copy of `jpeg`.
std::vector<std::uint8_t> with_declared_size(std::vector<std::uint8_t> jpeg, int w, int h) {
  for (std::size_t i = 2; i + 8 < jpeg.size(); ++i)
    if (jpeg[i] == 0xFF && (jpeg[i + 1] == 0xC0 || jpeg[i + 1] == 0xC2)) {
      // FF C0, length(2), precision(1), height(2), width(2)
      jpeg[i + 5] = static_cast<std::uint8_t>(h >> 8);
      jpeg[i + 6] = static_cast<std::uint8_t>(h & 255);
      jpeg[i + 7] = static_cast<std::uint8_t>(w >> 8);
      jpeg[i + 8] = static_cast<std::uint8_t>(w & 255);
      return jpeg;
    }
  ADD_FAILURE() << "no SOF marker";
  return jpeg;
}

TEST_F(JpegCorrupt, HugeDeclaredSizeIsRefusedBeforeAllocation) {
  // 60000 x 60000 passes TurboJPEG's own 65500 limit: our pixel limit must refuse it
  // before a 10 GB buffer is allocated.
  ImageU8 out;
  Status st = decode_into_used(with_declared_size(good_, 60000, 60000), out);
  EXPECT_EQ(st.code(), StatusCode::kBadFormat);
  EXPECT_NE(st.message().find("60000x60000"), std::string::npos) << st.message();
  EXPECT_TRUE(out.empty());
  // Above TurboJPEG's limit: refused by the header parser.
  st = decode_into_used(with_declared_size(good_, 65535, 65535), out);
  EXPECT_EQ(st.code(), StatusCode::kBadFormat) << st.to_string();
  EXPECT_TRUE(out.empty());
}

TEST_F(JpegCorrupt, DecoderRecoversAfterEveryKindOfFailure) {
  // Each failure kind followed by the good stream: the decoder must not stay broken.
  std::vector<std::vector<std::uint8_t>> bad;
  bad.emplace_back(good_.begin(), good_.begin() + 20);                       // inside the header
  bad.emplace_back(good_.begin(), good_.begin() + good_.size() / 8);         // inside the tables
  bad.emplace_back(good_.begin(), good_.begin() + good_.size() * 3 / 4);     // inside the scan
  bad.push_back(with_declared_size(good_, 60000, 60000));
  bad.push_back(std::vector<std::uint8_t>(500, 0xFF));
  for (std::size_t k = 0; k < bad.size(); ++k) {
    ImageU8 out;
    EXPECT_FALSE(dec_.decode(bad[k].data(), bad[k].size(), 3, out).is_ok()) << k;
    const Status st = dec_.decode(good_.data(), good_.size(), 3, out);
    EXPECT_TRUE(st.is_ok()) << "after failure " << k << ": " << st.to_string();
    EXPECT_EQ(out.width(), 160);
  }
}

TEST_F(JpegCorrupt, BadDecodeArguments) {
  ImageU8 out;
  Status st = dec_.decode(good_.data(), good_.size(), 4, out);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("channels"), std::string::npos);
  st = dec_.decode(nullptr, 0, 3, out);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("data"), std::string::npos);
}

}  // namespace
}  // namespace depthcue::codec
