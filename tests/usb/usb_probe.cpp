// depthcue_usb_probe: a second host process for the USB tests in the VM.
//
//   depthcue_usb_probe echo URI          connect, send one record, expect it back
//   depthcue_usb_probe hold-and-die URI  connect, wait for a first byte from the
//                                        device, then exit at once without closing
//                                        (a host process that crashes mid-session)
// Exit status: 0 done, 2 usage, 10 + the StatusCode of the failure (13 = kUnavailable).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>

#include "depthcue/protocol/framing.h"
#include "depthcue/usb/host_stream.h"

using namespace depthcue;
using std::chrono::milliseconds;

static int failed(const Status& s) {
  std::fprintf(stderr, "probe: %s\n", s.to_string().c_str());
  return 10 + static_cast<int>(s.code());
}

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: depthcue_usb_probe echo|hold-and-die URI\n");
    return 2;
  }
  const std::string mode = argv[1];
  usb::UsbAddress a;
  if (Status s = usb::parse_usb_uri(argv[2], &a); !s.is_ok()) return failed(s);
  Status s;
  auto stream = usb::UsbHostStream::connect(a, milliseconds(5000), &s);
  if (!stream) return failed(s);
  std::printf("probe: connected to %s\n", stream->peer().c_str());
  std::fflush(stdout);
  if (mode == "echo") {
    protocol::RecordWriter w(*stream, {});
    protocol::RecordReader r(*stream, {});
    if (Status e = w.write(protocol::MessageType::kHeartbeat, "probe", nullptr, 0, milliseconds(5000)); !e.is_ok())
      return failed(e);
    protocol::RecordHeader h;
    bool closed = false;
    std::string msg;
    if (Status e = r.read_header(&h, milliseconds(10000), &closed); !e.is_ok()) return failed(e);
    if (closed) return failed({StatusCode::kIoError, "the device ended the session before answering"});
    if (Status e = r.read_message(h, &msg, milliseconds(5000)); !e.is_ok()) return failed(e);
    if (msg != "probe") return failed({StatusCode::kBadFormat, "echo came back as '" + msg + "'"});
    std::printf("probe: echo ok\n");
    return 0;
  }
  if (mode == "hold-and-die") {
    char b;
    std::size_t got = 0;
    if (Status e = stream->read_some(&b, 1, milliseconds(10000), &got); !e.is_ok()) return failed(e);
    std::printf("probe: holding a session with bytes queued; exiting without closing\n");
    std::fflush(stdout);
    ::_exit(0);
  }
  std::fprintf(stderr, "probe: unknown mode '%s'\n", mode.c_str());
  return 2;
}
