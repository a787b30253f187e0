// depthcue: the byte transport under the framing.
//
// The framing (framing.h) reads and writes records through this interface only,
// so it is the same over TCP (tcp.h) and, later, over USB bulk endpoints.
//
// Thread-safety: one reader thread and one writer thread may use a stream at the
// same time; shutdown() may be called from any thread and wakes both.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>

#include "depthcue/status.h"

namespace depthcue::protocol {

struct ConstBuffer {
  const void* data = nullptr;
  std::size_t size = 0;
};

class ByteStream {
 public:
  virtual ~ByteStream() = default;
  /// Reads between 1 and `size` bytes into `buf`, waiting at most `timeout` for
  /// the first byte. *got = 0 with an ok status means an orderly end of stream.
  /// kTimeout: nothing arrived in time. kIoError: the transport failed or was shut down.
  virtual Status read_some(void* buf, std::size_t size, std::chrono::milliseconds timeout,
                           std::size_t* got) = 0;
  /// Writes every byte of the buffers, in order. Waits at most `timeout` for the
  /// transport to accept more bytes each time it is full (a peer that does not read
  /// for that long is kTimeout; the stream is then unusable).
  virtual Status write_all(const ConstBuffer* buffers, int count,
                           std::chrono::milliseconds timeout) = 0;
  /// Waits at most `timeout` until a write of a few bytes would not block
  /// (true), or returns false. Used by the sender to keep control records from
  /// queueing behind frame data (docs/PROTOCOL.md, "Priorities").
  virtual bool wait_writable(std::chrono::milliseconds timeout) = 0;
  /// Ends the stream both ways; blocked reads and writes return at once.
  virtual void shutdown() = 0;
  /// Ends this side's sending after what was written (TCP: FIN after the data),
  /// while reads go on until the peer ends its side. False where the transport has
  /// no half close (shutdown() is then the only end). Called by the writer thread.
  virtual bool shutdown_write() { return false; }
  /// After shutdown_write(): true once the peer has acknowledged every byte
  /// written and the end (TCP: the send queue, SIOCOUTQ, is empty). What a peer's
  /// kernel has acknowledged is in its receive buffer (read or not) and, on Linux,
  /// survives a later reset; false while anything is unacknowledged, and where the
  /// transport cannot tell.
  virtual bool peer_has_everything() { return false; }
  /// True where a failed write (the peer reset or closed the connection) leaves the
  /// stream in an error state that read_some() reaches by itself, after returning
  /// what had arrived before it (TCP). The writer may then leave the end to the
  /// reader instead of calling shutdown(), which would throw that data away.
  virtual bool reader_sees_write_errors() const { return false; }
  /// A label for logs: "127.0.0.1:40312".
  virtual std::string peer() const = 0;
};

}  // namespace depthcue::protocol
