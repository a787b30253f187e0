// depthcue: the device side of the USB transport. A FunctionFS function (a USB
// gadget function served from user space) whose sessions are ByteStreams, so the
// control server runs the same framing over USB as over TCP (docs/USB.md).
//
//   GadgetOptions o;                        // ffs_dir = /dev/usb-ffs/depthcue
//   Status st;
//   auto l = GadgetListener::open(o, &st);  // writes descriptors, binds the UDC
//   while (auto stream = l->accept(std::chrono::seconds(1), &st)) { ... }
//
// The FunctionFS instance is created and mounted beforehand, through configfs
// (device/usb/depthcue-usb-gadget.sh setup). open() writes the descriptors and
// strings to ep0 (a gadget can be bound only after that), opens the two bulk
// endpoints and, unless told not to, writes the name of a UDC to the gadget's
// `UDC` file: the host then sees the device. Closing (destruction) unbinds it:
// FunctionFS detaches the gadget when ep0 is closed.
//
// Sessions (wire.h): a host's OPEN_SESSION makes a new session, returned by
// accept(); it ends the session before it, if any (its stream fails with
// kIoError "replaced by a new session"). A link that goes down (cable pulled, UDC
// unbound, host unconfigured) ends the current session too; the listener stays,
// and the next session starts after the link comes back.
//
// I/O is asynchronous (Linux AIO on the endpoint files, one engine thread for ep0
// events and completions): several reads are kept queued on OUT, and writes are
// copied into a ring of buffers and queued on IN up to `max_write_in_flight`
// bytes, so write_all returns once its bytes are queued, not delivered.
//
// States of the listener: Open (link down) <-> Configured (host set a
// configuration) ; a session exists only while Configured. Every call checks.
//
// Thread-safety: GadgetListener is thread-safe (accept() from one thread,
// shutdown() and state() from any). Its streams are ByteStreams (one reader,
// one writer, shutdown() from any), and may outlive the listener (they fail
// with kIoError once it is gone).
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "depthcue/protocol/byte_stream.h"
#include "depthcue/status.h"
#include "depthcue/usb/ffs_descriptors.h"

namespace depthcue::usb {

constexpr char kDefaultFfsDir[] = "/dev/usb-ffs/depthcue";

struct GadgetOptions {
  /// Mount point of the function's functionfs instance (ep0 lives there).
  std::string ffs_dir = kDefaultFfsDir;
  /// UDC to bind the gadget to once the descriptors are written: "auto" (the
  /// first in /sys/class/udc), a name ("dummy_udc.0", "3550000.usb"), or "none"
  /// (someone else writes the gadget's UDC file, e.g. the set-up script).
  std::string udc = "auto";
  /// configfs gadget folder; empty: found from the functionfs instance name.
  std::string gadget_dir;
  /// When not empty and the gadget is found, written to the gadget's serial
  /// number string before binding (usb://serial/SERIAL then finds it).
  std::string serial;
  FfsDescriptorOptions descriptors;
  int read_buffers = 4;                          ///< reads kept queued on OUT, [1, 16]
  std::size_t read_buffer_bytes = 64 * 1024;     ///< each, a multiple of 1024
  int write_buffers = 8;                         ///< [1, 32]
  std::size_t write_buffer_bytes = 64 * 1024;    ///< each, a multiple of 1024
  std::size_t max_write_in_flight = 256 * 1024;  ///< queued on IN at most
  /// wait_writable() is true below this many queued bytes (the TCP transport's
  /// TCP_NOTSENT_LOWAT): control records overtake frame data beyond it.
  std::size_t writable_below = 128 * 1024;
  /// After shutdown(), written bytes still get this long to reach the host before
  /// the endpoints are halted (the host's end of stream).
  std::chrono::milliseconds linger{1000};
};

/// Parses the device side's listen address: "usb" (the defaults) or
/// "usb:FFS_DIR[?udc=NAME|auto|none]" ("usb:/dev/usb-ffs/depthcue?udc=none").
Status parse_gadget_listen(const std::string& spec, GadgetOptions* out);
/// True for "usb" and "usb:..." but not "usb://..." (the host's form): what a service dispatches on.
bool is_gadget_listen(const std::string& spec);

enum class LinkState {
  kDown,        ///< not bound to a UDC, or no host has configured the device
  kConfigured,  ///< a host set the configuration: sessions can open
};
const char* to_string(LinkState s);

struct GadgetStatistics {
  std::uint64_t sessions = 0;          ///< sessions opened since open()
  std::uint64_t link_ups = 0;          ///< times a host configured the device
  std::uint64_t link_downs = 0;
  std::uint64_t bytes_in = 0;          ///< device -> host, delivered
  std::uint64_t bytes_out = 0;         ///< host -> device, received
  std::uint64_t zero_length_packets = 0;  ///< ZLPs written after aligned transfers
  std::uint16_t max_packet = 0;        ///< the IN endpoint's wMaxPacketSize now (0: link down)
};

class GadgetEngine;

class GadgetListener {
 public:
  /// Opens ep0, writes descriptors and strings, opens the endpoints, starts the
  /// engine thread and binds the UDC (see GadgetOptions::udc). Null with *status:
  /// kNotFound (no functionfs at ffs_dir, no such UDC), kFailedPrecondition
  /// (ep0 already in use, descriptors refused), kInvalidArgument (options),
  /// kIoError.
  static std::unique_ptr<GadgetListener> open(const GadgetOptions& options, Status* status);
  ~GadgetListener();
  GadgetListener(const GadgetListener&) = delete;
  GadgetListener& operator=(const GadgetListener&) = delete;

  /// Waits at most `timeout` for a host to open a session: its stream, or null
  /// with *status kTimeout (none came) or kAborted (shut down).
  std::unique_ptr<protocol::ByteStream> accept(std::chrono::milliseconds timeout, Status* status);
  /// Wakes accept() (kAborted) and accepts no more sessions. The current
  /// session goes on (its GOODBYE can still go out) until its stream is shut
  /// down or the listener destroyed. Idempotent.
  void shutdown();

  LinkState link_state() const;
  GadgetStatistics statistics() const;
  /// "usb:/dev/usb-ffs/depthcue (gadget /sys/kernel/config/usb_gadget/depthcue, UDC dummy_udc.0)"
  std::string describe() const;
  /// The UDC this listener bound the gadget to ("" when udc = none).
  std::string bound_udc() const;

 private:
  explicit GadgetListener(std::shared_ptr<GadgetEngine> engine) : engine_(std::move(engine)) {}
  std::shared_ptr<GadgetEngine> engine_;
};

}  // namespace depthcue::usb
