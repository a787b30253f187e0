// Tests of depthcue::codec::H264Encoder / H264Decoder (x264, libavcodec) and
// the Annex-B splitter.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "depthcue/codec/h264.h"

namespace depthcue::codec {
namespace {

// A photo-like picture that moves: smooth gradients, hard-edged blocks and mild
// texture, shifted by `t` px per frame, so that motion search and intra refresh
// both have work.
ImageU8 moving_image(int w, int h, int t) {
  ImageU8 img(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int u = x + 2 * t;  // the scene moves left 2 px per frame
      std::uint32_t hsh = static_cast<std::uint32_t>(u) * 2654435761u ^ static_cast<std::uint32_t>(y) * 40503u;
      hsh ^= hsh >> 13;
      const int noise = static_cast<int>(hsh & 7u) - 4;
      const bool block = ((u / 37) + (y / 29)) % 5 == 0;
      const double fx = static_cast<double>(u) / w, fy = static_cast<double>(y) / h;
      const int base[3] = {static_cast<int>(40 + 120 * std::fmod(fx, 1.0)), static_cast<int>(60 + 150 * fy),
                           static_cast<int>(120 + 90 * std::sin(6.0 * fx + 3.0 * fy))};
      for (int c = 0; c < 3; ++c) {
        const int v = base[c] + noise + (block ? 40 : 0);
        img.at(x, y, c) = static_cast<std::uint8_t>(v < 0 ? 0 : v > 255 ? 255 : v);
      }
    }
  return img;
}

double psnr(ImageView<const std::uint8_t> a, ImageView<const std::uint8_t> b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  double se = 0.0;
  for (int y = 0; y < a.height; ++y)
    for (int i = 0; i < a.width * 3; ++i) {
      const double d = static_cast<double>(a.row(y)[i]) - b.row(y)[i];
      se += d * d;
    }
  const double mse = se / (static_cast<double>(a.width) * a.height * 3);
  return mse == 0.0 ? 99.0 : 10.0 * std::log10(255.0 * 255.0 / mse);
}

H264EncoderSettings settings(int w, int h) {
  H264EncoderSettings s;
  s.width = w;
  s.height = h;
  s.bitrate_kbps = 4000;
  s.vbv_buffer_kbit = 4000 / 15;
  s.refresh_frames = 7;
  s.threads = 1;
  return s;
}

struct Encoded {
  std::vector<ImageU8> pictures;
  std::vector<H264AccessUnit> units;
};

Encoded encode_sequence(const H264EncoderSettings& s, int frames) {
  Status st;
  auto enc = H264Encoder::create(s, &st);
  EXPECT_TRUE(enc) << st.to_string();
  Encoded e;
  if (!enc) return e;
  for (int i = 0; i < frames; ++i) {
    e.pictures.push_back(moving_image(s.width, s.height, i));
    H264AccessUnit au;
    const Status es = enc->encode(e.pictures.back().cview(), i * 33333, &au);
    EXPECT_TRUE(es.is_ok()) << es.to_string();
    e.units.push_back(std::move(au));
  }
  return e;
}

TEST(AnnexB, SplitsThreeAndFourByteStartCodes) {
  const std::vector<std::uint8_t> b = {0xff, 0x00, 0x00, 0x00, 0x01, 0x67, 0xaa, 0xbb, 0x00, 0x00, 0x01,
                                       0x68, 0xcc, 0x00, 0x00, 0x00, 0x01, 0x65, 0x11, 0x22, 0x33, 0x00};
  const auto u = split_annex_b(b.data(), b.size());
  ASSERT_EQ(3u, u.size());
  EXPECT_EQ(7, u[0].type);
  EXPECT_EQ(3u, u[0].size);
  EXPECT_EQ(b.data() + 5, u[0].data);
  EXPECT_EQ(8, u[1].type);
  EXPECT_EQ(2u, u[1].size);  // the 4-byte start code's leading zero is neither unit's
  EXPECT_EQ(5, u[2].type);
  EXPECT_EQ(4u, u[2].size);  // the trailing zero is cut
  EXPECT_TRUE(has_parameter_sets(u));
  const std::vector<std::uint8_t> none = {0x67, 0x00, 0x00, 0x02, 0x01};
  EXPECT_TRUE(split_annex_b(none.data(), none.size()).empty());
  EXPECT_TRUE(split_annex_b(nullptr, 10).empty());
  const std::vector<std::uint8_t> only = {0x00, 0x00, 0x01};
  EXPECT_TRUE(split_annex_b(only.data(), only.size()).empty());
}

TEST(H264, SettingsAreCheckedNamingTheField) {
  struct Case {
    void (*bend)(H264EncoderSettings&);
    const char* field;
  } cases[] = {
      {[](H264EncoderSettings& s) { s.width = 15; }, "h264.width"},
      {[](H264EncoderSettings& s) { s.height = 9000; }, "h264.height"},
      {[](H264EncoderSettings& s) { s.width = 321; }, "h264.width x height"},
      {[](H264EncoderSettings& s) { s.fps = 0; }, "h264.fps"},
      {[](H264EncoderSettings& s) { s.bitrate_kbps = 99; }, "h264.bitrate_kbps"},
      {[](H264EncoderSettings& s) { s.vbv_buffer_kbit = 100001; }, "h264.vbv_buffer_kbit"},
      {[](H264EncoderSettings& s) { s.refresh_frames = 1; }, "h264.refresh_frames"},
      {[](H264EncoderSettings& s) { s.threads = -1; }, "h264.threads"},
  };
  for (const auto& c : cases) {
    H264EncoderSettings s = settings(320, 240);
    c.bend(s);
    Status st;
    EXPECT_FALSE(H264Encoder::create(s, &st));
    EXPECT_EQ(StatusCode::kInvalidArgument, st.code());
    EXPECT_EQ(0u, st.message().find(c.field)) << st.message();
  }
}

TEST(H264, EncodeRefusesAWrongImage) {
  Status st;
  auto enc = H264Encoder::create(settings(320, 240), &st);
  ASSERT_TRUE(enc) << st.to_string();
  H264AccessUnit au;
  const ImageU8 small = moving_image(160, 120, 0);
  EXPECT_EQ(StatusCode::kInvalidArgument, enc->encode(small.cview(), 0, &au).code());
  ImageU8 grey(320, 240, 1);
  EXPECT_EQ(StatusCode::kInvalidArgument, enc->encode(grey.cview(), 0, &au).code());
  const ImageU8 ok = moving_image(320, 240, 0);
  ASSERT_TRUE(enc->encode(ok.cview(), 100, &au).is_ok());
  EXPECT_EQ(StatusCode::kInvalidArgument, enc->encode(ok.cview(), 100, &au).code());  // pts must rise
  EXPECT_TRUE(au.bytes.empty());
}

// One IDR, then intra refresh: a keyframe (SPS, PPS, slice) every refresh_frames,
// no other IDR, one access unit per call, and the decoder gives back every
// picture in order, close to the input.
TEST(H264, StreamHasPeriodicKeyframesWithHeadersAndDecodes) {
  const H264EncoderSettings s = settings(320, 240);
  const int n = 30;
  const Encoded e = encode_sequence(s, n);
  ASSERT_EQ(static_cast<std::size_t>(n), e.units.size());
  Status st;
  auto dec = H264Decoder::create(&st);
  ASSERT_TRUE(dec) << st.to_string();
  int keyframes = 0;
  for (int i = 0; i < n; ++i) {
    const H264AccessUnit& au = e.units[i];
    ASSERT_FALSE(au.bytes.empty()) << "frame " << i;
    EXPECT_EQ(i == 0, au.idr) << "frame " << i;
    EXPECT_EQ(i % s.refresh_frames == 0, au.keyframe) << "frame " << i;
    const auto units = split_annex_b(au.bytes.data(), au.bytes.size());
    EXPECT_EQ(au.keyframe, has_parameter_sets(units)) << "frame " << i;
    for (const auto& u : units)
      if (i > 0) {
        EXPECT_NE(5, u.type) << "frame " << i << ": an IDR slice after the first frame";
      }
    keyframes += au.keyframe;
    ImageU8 out;
    bool got = false;
    const Status ds = dec->decode(au.bytes.data(), au.bytes.size(), &out, &got);
    ASSERT_TRUE(ds.is_ok()) << "frame " << i << ": " << ds.to_string();
    ASSERT_TRUE(got) << "frame " << i << ": no picture (a frame of delay?)";
    // On this picture x264 ultrafast at 4 Mbit/s measured 37-43 dB here; a
    // wrong stride, channel order or colour matrix falls far below 30.
    EXPECT_GT(psnr(e.pictures[i].cview(), out.cview()), 32.0) << "frame " << i;
  }
  EXPECT_EQ((n + s.refresh_frames - 1) / s.refresh_frames, keyframes);
  EXPECT_EQ(n, dec->pictures());
}

// A decoder that starts in the middle (as a late subscriber does) shows nothing
// until it has a keyframe, and a clean picture within two refresh periods.
TEST(H264, ALateDecoderShowsACleanPictureWithinTwoRefreshPeriods) {
  const H264EncoderSettings s = settings(320, 240);
  const int n = 40;
  const Encoded e = encode_sequence(s, n);
  for (int join : {3, 8, 13, 14, 20}) {
    Status st;
    auto dec = H264Decoder::create(&st);
    ASSERT_TRUE(dec) << st.to_string();
    int first = -1;
    for (int i = join; i < n && first < 0; ++i) {
      ImageU8 out;
      bool got = false;
      EXPECT_TRUE(dec->decode(e.units[i].bytes.data(), e.units[i].bytes.size(), &out, &got).is_ok());
      if (got) {
        first = i;
        EXPECT_GT(psnr(e.pictures[i].cview(), out.cview()), 32.0) << "join " << join << ": not clean";
      }
    }
    ASSERT_GE(first, 0) << "join " << join << ": never a picture";
    int next_key = join;
    while (!e.units[next_key].keyframe) ++next_key;
    EXPECT_GE(first, next_key) << "join " << join << ": a picture before any keyframe";
    EXPECT_LT(first - join, 2 * s.refresh_frames) << "join " << join;
  }
}

// The VBV holds the stream to the cap even on a picture too detailed for it.
TEST(H264, BitrateStaysWithinTheCap) {
  H264EncoderSettings s = settings(320, 240);
  s.bitrate_kbps = 300;
  s.vbv_buffer_kbit = 20;
  const int n = 60;
  const Encoded e = encode_sequence(s, n);
  std::size_t bytes = 0, largest = 0;
  for (int i = 1; i < n; ++i) {  // after the IDR
    bytes += e.units[i].bytes.size();
    largest = std::max(largest, e.units[i].bytes.size());
  }
  const double kbps = bytes * 8.0 / 1000.0 / ((n - 1) / 30.0);
  EXPECT_LT(kbps, s.bitrate_kbps * 1.15);
  // One frame may use the buffer, not more (with x264's rounding: 25 %).
  EXPECT_LT(largest * 8.0 / 1000.0, (s.vbv_buffer_kbit + s.bitrate_kbps / 30.0) * 1.25);
}

// Bytes that are not H.264 are refused or ignored, never crash, and leave the
// decoder able to decode a real stream afterwards.
TEST(H264, GarbageDoesNotBreakTheDecoder) {
  Status st;
  auto dec = H264Decoder::create(&st);
  ASSERT_TRUE(dec) << st.to_string();
  ImageU8 out;
  bool got = true;
  EXPECT_EQ(StatusCode::kInvalidArgument, dec->decode(nullptr, 0, &out, &got).code());
  EXPECT_FALSE(got);
  std::uint32_t x = 1;
  for (int round = 0; round < 20; ++round) {
    std::vector<std::uint8_t> junk(1000 + round * 37);
    for (auto& b : junk) b = static_cast<std::uint8_t>((x = x * 1103515245u + 12345u) >> 24);
    if (round % 2 == 0) {  // start codes with random NAL headers, SPS and PPS among them
      for (std::size_t i = 0; i + 4 < junk.size(); i += 97) {
        junk[i] = 0;
        junk[i + 1] = 0;
        junk[i + 2] = 1;
        junk[i + 3] = static_cast<std::uint8_t>(0x60 | (7 + (i / 97) % 3));
      }
    }
    (void)dec->decode(junk.data(), junk.size(), &out, &got);
  }
  dec->reset();
  const Encoded e = encode_sequence(settings(320, 240), 3);
  int pictures = 0;
  for (const auto& au : e.units) {
    ASSERT_TRUE(dec->decode(au.bytes.data(), au.bytes.size(), &out, &got).is_ok());
    pictures += got;
  }
  EXPECT_EQ(3, pictures);
  EXPECT_EQ(320, out.width());
}

}  // namespace
}  // namespace depthcue::codec
