// depthcue host SDK: the host side of the USB transport, a ByteStream over the
// depthcue interface's bulk endpoints through libusb (docs/USB.md).
//
//   Status st;
//   UsbAddress a;
//   parse_usb_uri("usb://1209:0001", &a);
//   auto s = UsbHostStream::connect(a, std::chrono::seconds(2), &st);
//   // then the same RecordReader/RecordWriter as over TCP
//
// connect() finds the device, opens it, claims the interface (one process at a
// time: another process's claim is kUnavailable "in use"), clears both halts,
// asks for a session (OPEN_SESSION, wire.h) and reads up to its marker (what
// comes before it belongs to an earlier session and is dropped). Reads keep `in_transfers`
// asynchronous bulk IN transfers queued; writes are copied into up to
// `out_transfers` asynchronous bulk OUT transfers, so write_all returns once its
// bytes are queued. Completions run on one libusb event thread shared by the
// process.
//
// End of stream: the device halts its endpoints when it ends the session; the
// STALL reads here as an orderly end (read_some: *got = 0). An unplugged device
// is kIoError "... was unplugged". The destructor lets queued writes finish
// (linger), tells the device (CLOSE_SESSION), and releases the interface.
//
// Thread-safety: as ByteStream (one reader and one writer thread, shutdown()
// from any); statistics() from any.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "depthcue/protocol/byte_stream.h"
#include "depthcue/status.h"
#include "depthcue/usb/host_devices.h"
#include "depthcue/usb/host_uri.h"

namespace depthcue::usb {

struct UsbHostOptions {
  int in_transfers = 4;                       ///< bulk IN transfers kept queued, [1, 32]
  std::size_t in_transfer_bytes = 64 * 1024;  ///< each, a multiple of 1024 in (0, 4 MiB]
  int out_transfers = 4;                      ///< [1, 32]
  std::size_t out_transfer_bytes = 64 * 1024; ///< each, a multiple of 1024 in (0, 4 MiB]
  /// wait_writable() is true below this many queued OUT bytes.
  std::size_t writable_below = 128 * 1024;
  std::chrono::milliseconds control_timeout{1000};  ///< OPEN_SESSION / CLOSE_SESSION
  std::chrono::milliseconds linger{1000};           ///< queued writes get this long at close
  /// A claimed interface is retried this long (this process's previous session
  /// may still be releasing it) before connect() says "in use".
  std::chrono::milliseconds busy_retry{1000};
};

struct UsbHostStatistics {
  std::uint64_t bytes_in = 0, bytes_out = 0;
  std::uint64_t in_transfers = 0, out_transfers = 0;  ///< completed
  std::uint64_t zero_length_in = 0;                   ///< zero-length IN transfers skipped
  std::uint64_t stale_bytes_dropped = 0;  ///< bytes before the session's marker (an earlier session's)
  std::uint32_t session_id = 0;
};

class UsbHostStreamImpl;

class UsbHostStream final : public protocol::ByteStream {
 public:
  /// Null with *status on failure: kNotFound (no such depthcue device attached),
  /// kUnavailable (in use by another process, permission denied, the device
  /// refused the session), kFailedPrecondition (another wire version), kTimeout,
  /// kIoError.
  static std::unique_ptr<UsbHostStream> connect(const UsbAddress& address, std::chrono::milliseconds timeout,
                                                Status* status, const UsbHostOptions& options = {});
  ~UsbHostStream() override;
  UsbHostStream(const UsbHostStream&) = delete;
  UsbHostStream& operator=(const UsbHostStream&) = delete;

  Status read_some(void* buf, std::size_t size, std::chrono::milliseconds timeout, std::size_t* got) override;
  Status write_all(const protocol::ConstBuffer* buffers, int count, std::chrono::milliseconds timeout) override;
  bool wait_writable(std::chrono::milliseconds timeout) override;
  void shutdown() override;
  /// "usb://serial/SIM-0042 (1-1, session 3)"
  std::string peer() const override;

  const UsbDeviceInfo& device() const;
  UsbHostStatistics statistics() const;

 private:
  explicit UsbHostStream(std::unique_ptr<UsbHostStreamImpl> impl);
  std::unique_ptr<UsbHostStreamImpl> impl_;
};

}  // namespace depthcue::usb
