// depthcue: the FunctionFS descriptor and string blobs of the depthcue function
// (docs/USB.md, "Descriptors"), written to ep0 before the gadget is bound.
//
// One interface (vendor class, depthcue subclass and protocol, wire.h) with two
// bulk endpoints, in this order: IN (the function's ep1 file) and OUT (ep2), for
// full speed (64-byte packets), high speed (512) and SuperSpeed (1024, with an
// endpoint companion). FunctionFS numbers the interface and the endpoints; the
// host reads the real addresses from the configuration descriptor.
//
// Thread-safety: pure functions.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "depthcue/status.h"

namespace depthcue::usb {

struct FfsDescriptorOptions {
  std::string interface_name = "depthcue";  ///< iInterface string (US English), 1..126 ASCII chars
  std::uint8_t ss_max_burst = 4;            ///< SuperSpeed bMaxBurst, [0, 15] (packets per burst - 1)
};

/// The usb_functionfs_descs_head_v2 blob (FS, HS and SS descriptors). kInvalidArgument
/// names a bad option.
Status build_ffs_descriptors(const FfsDescriptorOptions& options, std::vector<std::uint8_t>* out);
/// The usb_functionfs_strings_head blob (language 0x0409, one string).
Status build_ffs_strings(const FfsDescriptorOptions& options, std::vector<std::uint8_t>* out);

/// Offsets into the descriptor blob, for tests and logs.
constexpr std::uint16_t kFullSpeedPacket = 64;
constexpr std::uint16_t kHighSpeedPacket = 512;
constexpr std::uint16_t kSuperSpeedPacket = 1024;

}  // namespace depthcue::usb
