// depthcue: a RequestHandler that serves device info and subscriptions only, for
// programs that run a ControlServer without the whole Service (the transport
// benchmarks over TCP and USB). Every other request is answered kUnavailable,
// naming the program.
//
// Thread-safety: handle() is reentrant (called on several connections' readers).
#pragma once

#include <string>
#include <utility>

#include "depthcue/device/control_server.h"
#include "depthcue/protocol/adapter.h"

namespace depthcue::device {

class StreamOnlyHandler final : public RequestHandler {
 public:
  /// `program`: named in the refusal of any other request.
  StreamOnlyHandler(protocol::DeviceInfo info, std::string program)
      : info_(std::move(info)), program_(std::move(program)) {}
  void handle(const v1::Request& req, Connection& c, v1::Response* resp) override {
    Status s;
    if (req.has_get_info()) {
      protocol::to_proto(info_, resp->mutable_get_info());
    } else if (req.has_subscribe()) {
      protocol::SubscribeOptions o;
      std::string field;
      s = protocol::from_proto(req.subscribe(), &o, &field);
      std::uint32_t id = 0;
      if (s.is_ok()) s = c.subscribe(o, &id);
      if (s.is_ok()) resp->mutable_subscribe()->set_subscription_id(id);
    } else if (req.has_unsubscribe()) {
      s = c.unsubscribe(req.unsubscribe().subscription_id());
      if (s.is_ok()) resp->mutable_unsubscribe();
    } else {
      s = {StatusCode::kUnavailable, "not in " + program_};
    }
    protocol::to_proto(protocol::to_result(s), resp->mutable_result());
  }

 private:
  protocol::DeviceInfo info_;
  std::string program_;
};

}  // namespace depthcue::device
