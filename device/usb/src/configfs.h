// configfs helpers of the gadget listener: which gadget holds a FunctionFS
// instance, its serial number string, and its UDC binding.
#pragma once

#include <string>

#include "depthcue/status.h"

namespace depthcue::usb {

/// The configfs gadget folder (".../usb_gadget/NAME") whose functions/ffs.INSTANCE
/// is the FunctionFS mounted at `ffs_dir`; "" if none (not mounted, no configfs,
/// or a gadget not made through configfs).
std::string find_gadget_of_functionfs(const std::string& ffs_dir);
/// Writes strings/0x409/serialnumber (creating strings/0x409).
Status set_gadget_serial(const std::string& gadget_dir, const std::string& serial);
/// Binds the gadget: `udc` is "auto" (the first of /sys/class/udc) or a name.
/// Already bound: ok, *bound = the UDC it has. *bound = the UDC now.
Status bind_gadget(const std::string& gadget_dir, const std::string& udc, std::string* bound);
Status unbind_gadget(const std::string& gadget_dir);

}  // namespace depthcue::usb
