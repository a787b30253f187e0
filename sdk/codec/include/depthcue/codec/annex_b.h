// depthcue: the NAL units of an H.264 Annex-B byte stream (ITU-T H.264 annex B:
// each unit after a 00 00 01 start code, or 00 00 00 01). Header-only and free of
// any codec library, so the host SDK can hand out NAL units in every build.
//
// Thread-safety: reentrant.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace depthcue::codec {

/// One NAL unit inside an Annex-B buffer: a view of its bytes after the start
/// code (the header byte first), valid while the buffer lives.
struct NalUnit {
  int type = 0;  ///< nal_unit_type, [0, 31]: 1 slice, 5 IDR slice, 6 SEI, 7 SPS, 8 PPS, 9 AUD
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};

/// The NAL units of an Annex-B buffer, in order. Bytes before the first start
/// code are skipped, and a unit's trailing zero bytes (the next 4-byte start
/// code's first byte, or padding) are not part of it; a buffer without a start
/// code has none.
inline std::vector<NalUnit> split_annex_b(const std::uint8_t* data, std::size_t size) {
  std::vector<NalUnit> units;
  if (data == nullptr) return units;
  std::size_t begin = 0;
  bool open = false;
  auto close = [&](std::size_t end) {
    if (!open) return;
    while (end > begin && data[end - 1] == 0) --end;
    if (end > begin) units.push_back({data[begin] & 0x1f, data + begin, end - begin});
  };
  std::size_t i = 0;
  while (i + 3 <= size) {
    if (data[i] == 0 && data[i + 1] == 0 && data[i + 2] == 1) {
      close(i);
      i += 3;
      begin = i;
      open = true;
    } else {
      ++i;
    }
  }
  close(size);
  return units;
}

/// Whether the units hold an SPS (7), a PPS (8) and a slice (1 or 5): a decoder
/// can start here when the slice is an IDR or a recovery point follows.
inline bool has_parameter_sets(const std::vector<NalUnit>& units) {
  bool sps = false, pps = false, slice = false;
  for (const auto& u : units) {
    sps |= u.type == 7;
    pps |= u.type == 8;
    slice |= u.type == 1 || u.type == 5;
  }
  return sps && pps && slice;
}

}  // namespace depthcue::codec
