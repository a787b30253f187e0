// Writes the seed corpus of every fuzz target: a few valid inputs each, made by
// the project's own encoders (so they follow the formats as the code writes
// them), and inputs that once broke a target (kept as regressions).
//
//   depthcue-fuzz-seeds tests/fuzz/corpus
//
// Files are named after what they hold; running it again rewrites the same bytes
// and leaves other files alone (the inputs libFuzzer saved when a target broke,
// regression_crash-*, are kept as they came).
#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "depthcue/codec/jpeg.h"
#include "depthcue/io/disparity_file.h"
#include "depthcue/io/pfm.h"
#include "depthcue/io/pnm.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/framing.h"
#include "depthcue/stereo/calibration.h"
#include "depthcue/usb/wire.h"

namespace v1 = depthcue::v1;
namespace io = depthcue::io;
using Bytes = std::vector<std::uint8_t>;
using depthcue::protocol::MessageType;

namespace {

std::string g_root;
int g_files = 0;

void ensure_dir(const std::string& d) {
  if (::mkdir(d.c_str(), 0755) != 0 && errno != EEXIST) {
    std::perror(d.c_str());
    std::exit(1);
  }
}

void put(const std::string& target, const std::string& name, const void* data, std::size_t size) {
  ensure_dir(g_root + "/" + target);
  const std::string path = g_root + "/" + target + "/" + name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f || std::fwrite(data, 1, size, f) != size || std::fclose(f) != 0) {
    std::perror(path.c_str());
    std::exit(1);
  }
  ++g_files;
}
void put(const std::string& target, const std::string& name, const Bytes& b) { put(target, name, b.data(), b.size()); }
void put(const std::string& target, const std::string& name, const std::string& s) {
  put(target, name, s.data(), s.size());
}
// A selector byte in front (targets that read their first byte as a choice).
void put_with(const std::string& target, const std::string& name, std::uint8_t first, const void* data,
              std::size_t size) {
  Bytes b{first};
  const auto* p = static_cast<const std::uint8_t*>(data);
  b.insert(b.end(), p, p + size);
  put(target, name, b);
}

void must(const depthcue::Status& s, const char* what) {
  if (!s.is_ok()) {
    std::fprintf(stderr, "depthcue-fuzz-seeds: %s: %s\n", what, s.to_string().c_str());
    std::exit(1);
  }
}

const char* kMiddlebury =
    "cam0=[999.421 0 294.182; 0 999.421 252.932; 0 0 1]\n"
    "cam1=[999.421 0 326.96; 0 999.421 252.932; 0 0 1]\n"
    "doffs=32.778\nbaseline=193.001\nwidth=741\nheight=497\nndisp=70\n";
// KITTI calib_cam_to_cam.txt, the colour pair's raw and rectified keys.
const char* kKitti =
    "calib_time: 09-Jan-2012 13:57:47\n"
    "S_02: 1.392000e+03 5.120000e+02\n"
    "K_02: 9.597910e+02 0.000000e+00 6.960217e+02 0.000000e+00 9.569251e+02 2.241806e+02 0.0 0.0 1.0\n"
    "D_02: -3.691481e-01 1.968681e-01 1.353473e-03 5.677587e-04 -6.770705e-02\n"
    "R_02: 9.999758e-01 -5.267463e-03 -4.552439e-03 5.251945e-03 9.999804e-01 -3.413835e-03 "
    "4.570332e-03 3.389843e-03 9.999838e-01\n"
    "T_02: 5.956621e-02 2.900141e-04 2.577209e-03\n"
    "S_rect_02: 1.242000e+03 3.750000e+02\n"
    "P_rect_02: 7.215377e+02 0.000000e+00 6.095593e+02 4.485728e+01 0.000000e+00 7.215377e+02 "
    "1.728540e+02 2.163791e-01 0.0 0.0 1.0 2.745884e-03\n"
    "S_03: 1.392000e+03 5.120000e+02\n"
    "K_03: 9.037596e+02 0.000000e+00 6.957519e+02 0.000000e+00 9.019653e+02 2.242509e+02 0.0 0.0 1.0\n"
    "D_03: -3.639558e-01 1.788651e-01 6.029694e-04 -3.922424e-04 -5.382460e-02\n"
    "R_03: 9.995599e-01 1.699522e-02 -2.431313e-02 -1.704422e-02 9.998531e-01 -1.809756e-03 "
    "2.427880e-02 2.223358e-03 9.997028e-01\n"
    "T_03: -4.731050e-01 5.551470e-03 -5.250882e-03\n"
    "S_rect_03: 1.242000e+03 3.750000e+02\n"
    "P_rect_03: 7.215377e+02 0.000000e+00 6.095593e+02 -3.395242e+02 0.000000e+00 7.215377e+02 "
    "1.728540e+02 2.199936e+00 0.0 0.0 1.0 2.729905e-03\n";

// A small configuration that differs from the defaults in several groups, with
// a calibration.
depthcue::protocol::DeviceConfig sample_config() {
  depthcue::protocol::DeviceConfig c;
  c.params.levels = 4;
  c.stereo.source = depthcue::protocol::DisparitySource::kGroundTruth;
  c.stereo.max_disparity_px = 64;
  depthcue::stereo::StereoCalibration cal;
  must(depthcue::stereo::parse_middlebury_calibration(kMiddlebury, "calib.txt", &cal), "calibration");
  c.calibration = cal;
  return c;
}

// --- the targets ----------------------------------------------------------------

void framing() {
  const std::string t = "fuzz_framing";
  auto rec = [](MessageType type, const google::protobuf::Message& m, const Bytes& payload = {}) {
    return depthcue::protocol::encode_record(type, m.SerializeAsString(), payload.empty() ? nullptr : payload.data(),
                                payload.size());
  };
  Bytes stream;
  auto add = [&](const Bytes& r) { stream.insert(stream.end(), r.begin(), r.end()); };
  v1::HelloReply hr;
  hr.mutable_result()->set_code(v1::RESULT_CODE_OK);
  hr.set_protocol_major(1);
  depthcue::protocol::Capabilities caps;
  caps.streams = {depthcue::protocol::StreamKind::kEnhanced, depthcue::protocol::StreamKind::kDisparity};
  caps.codecs = {depthcue::protocol::Codec::kRaw, depthcue::protocol::Codec::kJpeg};
  caps.max_message_bytes = 4096;
  depthcue::protocol::to_proto(caps, hr.mutable_capabilities());
  add(rec(MessageType::kHelloReply, hr));
  v1::Response resp;
  resp.set_request_id(7);
  resp.mutable_result()->set_code(v1::RESULT_CODE_OK);
  depthcue::protocol::to_proto(sample_config(), resp.mutable_get_config()->mutable_config());
  add(rec(MessageType::kResponse, resp));
  // A 4x2 grey frame in two parts: 5 bytes with the FRAME, 3 in a FRAME_DATA.
  depthcue::protocol::FrameMeta meta;
  meta.subscription_id = 1;
  meta.width_px = 4;
  meta.height_px = 2;
  meta.pixel_format = depthcue::protocol::PixelFormat::kGray8;
  meta.row_stride_bytes = 4;
  meta.payload_bytes = 8;
  meta.disparity_source = depthcue::protocol::DisparitySource::kGroundTruth;
  v1::FrameHeader fh;
  depthcue::protocol::to_proto(meta, &fh);
  add(rec(MessageType::kFrame, fh, {1, 2, 3, 4, 5}));
  v1::Heartbeat hb;
  hb.set_time_unix_ns(1);
  add(rec(MessageType::kHeartbeat, hb));
  add(depthcue::protocol::encode_record(MessageType::kFrameData, "", Bytes{6, 7, 8}.data(), 3));
  depthcue::protocol::Event ev;
  ev.kind = depthcue::protocol::Event::Kind::kConfigChanged;
  ev.generation = 2;
  ev.paths = {"focus.distance_m"};
  v1::Event e;
  depthcue::protocol::to_proto(ev, &e);
  add(rec(MessageType::kEvent, e));
  v1::Goodbye bye;
  bye.mutable_reason()->set_code(v1::RESULT_CODE_OK);
  add(rec(MessageType::kGoodbye, bye));
  put_with(t, "session_chunk3", 2, stream.data(), stream.size());
  // Frames that break the reassembly: a FRAME while one is in progress, FRAME_DATA
  // with no FRAME, more data than the frame holds.
  Bytes broken = rec(MessageType::kFrame, fh, {1, 2, 3});
  const Bytes again = rec(MessageType::kFrame, fh, {1, 2, 3, 4, 5, 6, 7, 8});
  broken.insert(broken.end(), again.begin(), again.end());
  put_with(t, "frame_during_frame", 4, broken.data(), broken.size());
  const Bytes orphan = depthcue::protocol::encode_record(MessageType::kFrameData, "", Bytes{1, 2}.data(), 2);
  put_with(t, "frame_data_without_frame", 7, orphan.data(), orphan.size());
  Bytes overrun = rec(MessageType::kFrame, fh, {1, 2, 3, 4, 5, 6});
  const Bytes tail = depthcue::protocol::encode_record(MessageType::kFrameData, "", Bytes{7, 8, 9, 10}.data(), 4);
  overrun.insert(overrun.end(), tail.begin(), tail.end());
  put_with(t, "frame_data_overruns", 5, overrun.data(), overrun.size());
  put_with(t, "session_chunk16", 15, stream.data(), stream.size());
  v1::DiscoveryReply dr;
  dr.set_nonce(42);
  dr.mutable_identity()->set_model("depthcue-sim");
  const Bytes d = rec(MessageType::kDiscoveryReply, dr);
  put_with(t, "discovery_reply_datagram", 0, d.data(), d.size());
}

void adapter() {
  const std::string t = "fuzz_proto_adapter";
  auto add = [&](const char* name, int kind, const google::protobuf::Message& m) {
    const std::string s = m.SerializeAsString();
    put_with(t, name, static_cast<std::uint8_t>(kind), s.data(), s.size());
  };
  v1::Configuration conf;
  depthcue::protocol::to_proto(depthcue::protocol::DeviceConfig{}, &conf);
  add("0_configuration_defaults", 0, conf);
  depthcue::protocol::to_proto(sample_config(), &conf);
  add("0_configuration_calibrated", 0, conf);
  depthcue::protocol::ConfigUpdate u;
  u.focus_distance_m(3).aperture_mm(8).contrast_gains({1.2f, 1.1f, 1.0f, 1.0f, 1.0f});
  v1::SetConfigRequest set;
  depthcue::protocol::to_proto(u, &set);
  add("1_set_config", 1, set);
  depthcue::protocol::ConfigUpdate cu;
  cu.calibration(sample_config().calibration);
  depthcue::protocol::to_proto(cu, &set);
  add("1_set_calibration", 1, set);
  v1::SubscribeRequest sub;
  depthcue::protocol::SubscribeOptions so;
  so.stream = depthcue::protocol::StreamKind::kEnhanced;
  so.codec = depthcue::protocol::Codec::kJpeg;
  so.jpeg_quality = 90;
  so.max_rate_fps = 10;
  depthcue::protocol::to_proto(so, &sub);
  add("2_subscribe", 2, sub);
  depthcue::protocol::FrameMeta meta;
  meta.subscription_id = 3;
  meta.width_px = 16;
  meta.height_px = 8;
  meta.row_stride_bytes = 48;
  meta.payload_bytes = 384;
  meta.disparity_source = depthcue::protocol::DisparitySource::kMatcher;
  meta.stages = {{"sgm", 1200}, {"eaaw", 800}};
  meta.focus.known = true;
  meta.focus.distance_m = 4;
  v1::FrameHeader fh;
  depthcue::protocol::to_proto(meta, &fh);
  add("3_frame_header", 3, fh);
  depthcue::protocol::Event ev;
  ev.kind = depthcue::protocol::Event::Kind::kStreamState;
  ev.subscription_id = 3;
  ev.state = depthcue::protocol::StreamStateKind::kStalled;
  ev.text = "the subscriber does not read";
  v1::Event e;
  depthcue::protocol::to_proto(ev, &e);
  add("4_event_stream_state", 4, e);
  v1::Result r;
  depthcue::protocol::to_proto(depthcue::protocol::Result{depthcue::protocol::ResultCode::kInvalidArgument, "focus.distance_m = -1 is out of range",
                                "focus.distance_m"},
                  &r);
  add("5_result", 5, r);
  depthcue::protocol::DeviceInfo info;
  info.identity = {"depthcue-sim", "SIM-0001", "0.1.0", "bench"};
  info.source = "synthetic 64x32";
  info.width_px = 64;
  info.height_px = 32;
  v1::GetInfoResponse gi;
  depthcue::protocol::to_proto(info, &gi);
  add("6_get_info", 6, gi);
  depthcue::protocol::Statistics st;
  st.frames_processed = 10;
  st.stages = {{"sgm", 1, 2, 3}};
  depthcue::protocol::ConnectionStatistics cs;
  cs.peer = "127.0.0.1:1";
  cs.subscriptions.push_back({});
  st.connections.push_back(cs);
  v1::Statistics sm;
  depthcue::protocol::to_proto(st, &sm);
  add("7_statistics", 7, sm);
  v1::HelloReply hr;
  hr.mutable_result()->set_code(v1::RESULT_CODE_OK);
  depthcue::protocol::to_proto(info.identity, hr.mutable_identity());
  add("8_hello_reply", 8, hr);
}

void config_json() {
  const std::string t = "fuzz_config_json";
  put(t, "defaults.json", depthcue::protocol::persisted_config_to_json(depthcue::protocol::DeviceConfig{}, "2024-01-01T00:00:00Z"));
  put(t, "calibrated.json", depthcue::protocol::persisted_config_to_json(sample_config(), "2024-01-01T00:00:00Z"));
  // Missing keys take the defaults.
  put(t, "partial.json", std::string("{\"format_version\": 1, \"config\": {\"focus\": {\"distance_m\": 3}}}\n"));
  // Regression: nesting deeper than the reader allows (32 levels). At 150000 levels
  // (900 kB) it overflowed the stack; that file is the gtest's
  // (Adapter.PersistedConfigNestedTooDeepIsRefused), this one is short enough to mutate.
  std::string deep = "{\"format_version\": 1, \"config\": {\"focus\": ";
  for (int i = 0; i < 40; ++i) deep += "{\"a\":";
  deep += "1" + std::string(40, '}') + "}}";
  put(t, "regression_nested_too_deep.json", deep);
}

void assignment() {
  const std::string t = "fuzz_assignment";
  // Every leaf as `get` prints it: PATH=VALUE lines that `set` takes back, four
  // to a file (the target reads four lines).
  const depthcue::protocol::DeviceConfig c;
  std::string four;
  int lines = 0, files = 0;
  for (const auto& path : depthcue::protocol::config_leaf_paths()) {
    if (path.rfind("calibration", 0) == 0 || path.rfind("previous_calibration", 0) == 0) continue;
    std::string v;
    must(depthcue::protocol::get_value_text(c, path, &v), "get_value_text");
    four += path + "=" + v + "\n";
    if (++lines == 4) {
      put(t, "leaves_" + std::to_string(files++) + ".txt", four);
      four.clear();
      lines = 0;
    }
  }
  if (!four.empty()) put(t, "leaves_" + std::to_string(files) + ".txt", four);
  put(t, "focus.txt", std::string("focus.mode=disparity\nfocus.disparity_px=45"));
  put(t, "gamma.txt", std::string("contrast.gamma=1.5,1.2,1,1,1"));
  put(t, "stereo.txt", std::string("stereo.source=ground_truth\nstereo.max_disparity_px=64"));
  // Regression: paths with an empty part ("." named no field, and its last was
  // taken). The fuzzer's own input is kept beside it (regression_crash-*).
  put(t, "regression_empty_path_part.txt", std::string(".=6\nfocus..distance_m=3\nfocus.=1"));
}

void usb_wire() {
  const std::string t = "fuzz_usb_wire";
  Bytes b(depthcue::usb::kOpenReplyBytes + depthcue::usb::kSessionMarkerBytes);
  depthcue::usb::OpenReply r;
  r.session_id = 0x12345678;
  depthcue::usb::encode_open_reply(r, b.data());
  depthcue::usb::encode_session_marker(r.session_id, b.data() + depthcue::usb::kOpenReplyBytes);
  put(t, "open_reply_and_marker", b);
  // Stale bytes of an earlier session before the marker.
  Bytes stale(b.begin(), b.begin() + depthcue::usb::kOpenReplyBytes);
  for (int i = 0; i < 20; ++i) stale.push_back(static_cast<std::uint8_t>(i * 7));
  stale.insert(stale.end(), b.begin() + depthcue::usb::kOpenReplyBytes, b.end());
  put(t, "stale_then_marker", stale);
  put(t, "uri_vid_pid", std::string("usb://1209:0001"));
  put(t, "uri_serial", std::string("usb://serial/SIM-0042%20a"));
}

template <typename T>
depthcue::Image<T> ramp(int w, int h, int c, int mod) {
  depthcue::Image<T> img(w, h, c);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w * c; ++x) img.row(y)[x] = static_cast<T>((x * 13 + y * 7) % mod);
  return img;
}

void pfm_pnm_disparity() {
  depthcue::ImageF grey(5, 3, 1), rgb(3, 2, 3);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 5; ++x) grey.at(x, y) = 0.5f * static_cast<float>(x + 10 * y);
  grey.at(2, 1) = INFINITY;  // Middlebury's "no ground truth"
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 9; ++x) rgb.row(y)[x] = 0.1f * static_cast<float>(x - y);
  Bytes b;
  must(io::encode_pfm(grey.cview(), io::Endian::kLittle, &b), "pfm");
  put("fuzz_pfm", "grey_little.pfm", b);
  put_with("fuzz_disparity_file", "pfm_scale1", 0, b.data(), b.size());
  must(io::encode_pfm(rgb.cview(), io::Endian::kBig, &b), "pfm");
  put("fuzz_pfm", "rgb_big.pfm", b);

  // Regression: 3e38 at scale 0.5 read as an infinite disparity, counted valid.
  depthcue::ImageF huge(1, 1, 1);
  huge.at(0, 0) = 3e38f;
  must(io::encode_pfm(huge.cview(), io::Endian::kLittle, &b), "pfm");
  put_with("fuzz_disparity_file", "regression_scaled_beyond_float", 3 << 1, b.data(), b.size());

  const auto g8 = ramp<std::uint8_t>(6, 4, 1, 256);
  must(io::encode_pnm(g8.cview(), &b), "pgm");
  put("fuzz_pnm", "grey8.pgm", b);
  put_with("fuzz_disparity_file", "pgm8_scale4", 1 | (1 << 1), b.data(), b.size());
  const auto c8 = ramp<std::uint8_t>(4, 3, 3, 256);
  must(io::encode_pnm(c8.cview(), &b), "ppm");
  put("fuzz_pnm", "rgb8.ppm", b);
  const auto g16 = ramp<std::uint16_t>(5, 4, 1, 1000);
  must(io::encode_pnm(g16.cview(), 65535, &b), "pgm16");
  put("fuzz_pnm", "grey16.pgm", b);
  put_with("fuzz_disparity_file", "pgm16_scale256", 1 | (2 << 1), b.data(), b.size());
  // The ASCII forms (P2, P3), with a comment.
  std::string p2 = "P2\n# a comment\n3 2\n1000\n";
  for (int i = 0; i < 6; ++i) p2 += std::to_string(i * 150) + (i % 3 == 2 ? "\n" : " ");
  put("fuzz_pnm", "grey_ascii.pgm", p2);
  std::string p3 = "P3\n2 1\n255\n";
  for (int i = 0; i < 6; ++i) p3 += std::to_string(i * 40) + " ";
  put("fuzz_pnm", "rgb_ascii.ppm", p3);
}

void calibration() {
  const std::string t = "fuzz_calibration";
  put(t, "middlebury_calib.txt", std::string(kMiddlebury));
  put(t, "kitti_calib_cam_to_cam.txt", std::string(kKitti));
  // The rectified projections only.
  std::string rect;
  for (const char* key : {"S_rect_02", "P_rect_02", "S_rect_03", "P_rect_03"}) {
    const char* p = std::strstr(kKitti, (std::string("\n") + key + ":").c_str());
    const char* e = std::strchr(p + 1, '\n');
    rect.append(p + 1, e + 1);
  }
  put(t, "kitti_rectified_only.txt", rect);
  // Regression: sizes beyond int's range were cast to int unchecked (UBSan).
  std::string wide = kMiddlebury;
  wide.replace(wide.find("width=741"), 9, "width=1e10");
  put(t, "regression_middlebury_width_beyond_int.txt", wide);
  std::string tall = rect;
  tall.replace(tall.find("1.242000e+03"), 12, "1.242000e+12");
  put(t, "regression_kitti_size_beyond_int.txt", tall);
}

void jpeg() {
  const std::string t = "fuzz_jpeg";
  depthcue::codec::JpegEncoder enc;
  Bytes b;
  const auto rgb = ramp<std::uint8_t>(24, 16, 3, 256);
  must(enc.encode(rgb.cview(), 80, b, depthcue::codec::ChromaSubsampling::k420), "jpeg");
  put_with(t, "rgb420_to_rgb", 1, b.data(), b.size());
  must(enc.encode(rgb.cview(), 95, b, depthcue::codec::ChromaSubsampling::k444), "jpeg");
  put_with(t, "rgb444_to_grey", 0, b.data(), b.size());
  const auto grey = ramp<std::uint8_t>(17, 9, 1, 256);
  must(enc.encode(grey.cview(), 50, b), "jpeg");
  put_with(t, "grey_to_rgb", 1, b.data(), b.size());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: depthcue-fuzz-seeds CORPUS_DIR (tests/fuzz/corpus)\n");
    return 2;
  }
  g_root = argv[1];
  ensure_dir(g_root);
  framing();
  adapter();
  config_json();
  assignment();
  usb_wire();
  pfm_pnm_disparity();
  calibration();
  jpeg();
  std::printf("depthcue-fuzz-seeds: %d files under %s\n", g_files, g_root.c_str());
  return 0;
}
