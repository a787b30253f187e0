// Helpers of the USB tests that run inside the VM (tests/vm, group usb): the
// gadget through device/usb/depthcue-usb-gadget.sh, waiting for the host side to
// see it, unplugging it (the gadget's UDC file), and child processes.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "depthcue/status.h"
#include "depthcue/usb/host_devices.h"
#include "depthcue/usb/host_uri.h"

namespace depthcue::usb::vmtest {

constexpr char kGadgetName[] = "dctest";
constexpr char kSerial[] = "DCUSB-VM-0001";
constexpr char kFfsDir[] = "/run/dcusb-ffs";

/// Inside the VM harness (DCVM=1) with a UDC (dummy_hcd): the tests can run.
bool usb_vm_ready(std::string* why_not);
/// depthcue-usb-gadget.sh ARGS (with --gadget/--function/--ffs-dir of the tests);
/// its exit code, output in *out.
int gadget_script(const std::string& command, const std::string& extra, std::string* out);
std::string gadget_dir();
std::string first_udc();
/// Writes the gadget's UDC file: a UDC name plugs it in, "" unplugs it.
Status write_udc(const std::string& name);
std::string read_udc();

UsbAddress serial_address();
/// Polls list_usb_devices until `a` is (or, for wait_gone, is no longer) attached.
Status wait_for_device(const UsbAddress& a, std::chrono::milliseconds timeout, UsbDeviceInfo* out = nullptr);
Status wait_gone(const UsbAddress& a, std::chrono::milliseconds timeout);

struct ProcessResult {
  int exit_code = -1;  ///< -1: did not exit in time (killed)
  std::string output;  ///< stdout and stderr
};
/// Runs argv (argv[0] a path) and waits at most `timeout`.
ProcessResult run_process(const std::vector<std::string>& argv, std::chrono::milliseconds timeout);
/// A program beside this test binary.
std::string sibling(const std::string& name);

}  // namespace depthcue::usb::vmtest
