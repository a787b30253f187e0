#include "depthcue/usb/ffs_descriptors.h"

#include <linux/usb/ch9.h>
#include <linux/usb/functionfs.h>

#include "depthcue/usb/wire.h"

namespace depthcue::usb {
namespace {

void put_le16(std::vector<std::uint8_t>* v, std::uint16_t x) {
  v->push_back(static_cast<std::uint8_t>(x));
  v->push_back(static_cast<std::uint8_t>(x >> 8));
}
void put_le32(std::vector<std::uint8_t>* v, std::uint32_t x) {
  for (int i = 0; i < 4; ++i) v->push_back(static_cast<std::uint8_t>(x >> (8 * i)));
}
void set_le32(std::vector<std::uint8_t>* v, std::size_t at, std::uint32_t x) {
  for (int i = 0; i < 4; ++i) (*v)[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(x >> (8 * i));
}

void put_interface(std::vector<std::uint8_t>* v) {
  v->push_back(USB_DT_INTERFACE_SIZE);
  v->push_back(USB_DT_INTERFACE);
  v->push_back(0);  // bInterfaceNumber: FunctionFS renumbers
  v->push_back(0);  // bAlternateSetting
  v->push_back(2);  // bNumEndpoints
  v->push_back(kInterfaceClass);
  v->push_back(kInterfaceSubClass);
  v->push_back(kInterfaceProtocol);
  v->push_back(1);  // iInterface: the first string of the strings blob
}

void put_bulk_endpoint(std::vector<std::uint8_t>* v, std::uint8_t address, std::uint16_t max_packet) {
  v->push_back(USB_DT_ENDPOINT_SIZE);  // the 7-byte form (no audio fields)
  v->push_back(USB_DT_ENDPOINT);
  v->push_back(address);
  v->push_back(USB_ENDPOINT_XFER_BULK);
  put_le16(v, max_packet);
  v->push_back(0);  // bInterval: unused for bulk
}

void put_ss_companion(std::vector<std::uint8_t>* v, std::uint8_t max_burst) {
  v->push_back(USB_DT_SS_EP_COMP_SIZE);
  v->push_back(USB_DT_SS_ENDPOINT_COMP);
  v->push_back(max_burst);
  v->push_back(0);  // bmAttributes: no streams
  put_le16(v, 0);   // wBytesPerInterval: periodic endpoints only
}

constexpr std::uint8_t kIn = 1 | USB_DIR_IN;
constexpr std::uint8_t kOut = 2 | USB_DIR_OUT;

Status check(const FfsDescriptorOptions& o) {
  if (o.interface_name.empty() || o.interface_name.size() > 126)
    return {StatusCode::kInvalidArgument, "usb interface name: " + std::to_string(o.interface_name.size()) +
                                              " characters, must be 1..126"};
  for (char c : o.interface_name)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e)
      return {StatusCode::kInvalidArgument, "usb interface name '" + o.interface_name +
                                                "' must be printable ASCII"};
  if (o.ss_max_burst > 15)
    return {StatusCode::kInvalidArgument, "usb ss_max_burst = " + std::to_string(o.ss_max_burst) +
                                              " is out of range [0, 15]"};
  return Status::ok();
}

}  // namespace

Status build_ffs_descriptors(const FfsDescriptorOptions& options, std::vector<std::uint8_t>* out) {
  if (Status s = check(options); !s.is_ok()) return s;
  std::vector<std::uint8_t> v;
  put_le32(&v, FUNCTIONFS_DESCRIPTORS_MAGIC_V2);
  put_le32(&v, 0);  // length, set below
  put_le32(&v, FUNCTIONFS_HAS_FS_DESC | FUNCTIONFS_HAS_HS_DESC | FUNCTIONFS_HAS_SS_DESC);
  put_le32(&v, 3);  // fs_count: interface + 2 endpoints
  put_le32(&v, 3);  // hs_count
  put_le32(&v, 5);  // ss_count: interface + 2 x (endpoint + companion)
  put_interface(&v);
  put_bulk_endpoint(&v, kIn, kFullSpeedPacket);
  put_bulk_endpoint(&v, kOut, kFullSpeedPacket);
  put_interface(&v);
  put_bulk_endpoint(&v, kIn, kHighSpeedPacket);
  put_bulk_endpoint(&v, kOut, kHighSpeedPacket);
  put_interface(&v);
  put_bulk_endpoint(&v, kIn, kSuperSpeedPacket);
  put_ss_companion(&v, options.ss_max_burst);
  put_bulk_endpoint(&v, kOut, kSuperSpeedPacket);
  put_ss_companion(&v, options.ss_max_burst);
  set_le32(&v, 4, static_cast<std::uint32_t>(v.size()));
  *out = std::move(v);
  return Status::ok();
}

Status build_ffs_strings(const FfsDescriptorOptions& options, std::vector<std::uint8_t>* out) {
  if (Status s = check(options); !s.is_ok()) return s;
  std::vector<std::uint8_t> v;
  put_le32(&v, FUNCTIONFS_STRINGS_MAGIC);
  put_le32(&v, 0);  // length, set below
  put_le32(&v, 1);  // str_count
  put_le32(&v, 1);  // lang_count
  put_le16(&v, 0x0409);
  v.insert(v.end(), options.interface_name.begin(), options.interface_name.end());
  v.push_back(0);
  set_le32(&v, 4, static_cast<std::uint32_t>(v.size()));
  *out = std::move(v);
  return Status::ok();
}

}  // namespace depthcue::usb
