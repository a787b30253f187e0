// depthcue: the content hash every frame carries (FrameHeader.content_hash,
// docs/PROTOCOL.md "Frames"): a cheap fingerprint of the camera's picture as
// captured, so that a host can tell a camera that repeats one frame (frames keep
// coming, their sequence numbers and timestamps advance, the picture does not
// change) from a live one.
//
// Which pixels: a grid of nx x ny points, nx = min(64, width), ny = min(48,
// height); point (i, j) is pixel x = (2i + 1) * width / (2 nx), y = (2j + 1) *
// height / (2 ny) (integer division), the centre of cell (i, j) when the picture
// is cut into nx x ny cells. The hash: FNV-1a 64 (offset basis
// 0xcbf29ce484222325, prime 0x100000001b3) over every channel byte of those
// pixels, rows of the grid top to bottom, each row left to right (R, G, B for
// an RGB picture). An empty picture hashes to the offset basis.
//
// 3072 pixels (9 KiB of an RGB picture) whatever its size: about 40 us on one
// core of the busy 2-core development machine (one byte-serial FNV chain). A
// real camera's sensor noise changes the sample on every frame; a scene rendered
// without noise that does not move (a still test pattern) hashes the same on
// every frame, which is exactly what a frozen camera looks like.
//
// Thread-safety: a pure function.
#pragma once

#include <cstdint>

#include "depthcue/image.h"

namespace depthcue::device {

constexpr int kContentHashColumns = 64;
constexpr int kContentHashRows = 48;

/// FNV-1a 64 of the sparse sample above of an 8-bit picture (any channel count).
std::uint64_t content_sample_hash(ImageView<const std::uint8_t> image);

}  // namespace depthcue::device
