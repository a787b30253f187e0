// depthcue Python bindings: connect and discover, the Device (configuration,
// calibration, statistics, events), subscriptions and frames.
//
// Lifetimes, as Python sees them:
//  - Device.close() (or leaving its `with` block, or the object's end) destroys
//    the SDK's Device; a later call on it raises FailedPrecondition "... is
//    closed". A call running in another thread at that moment keeps the SDK's
//    Device until it returns.
//  - A Subscription may outlive its Device: it then reports ended and next()
//    returns None, as the SDK's does.
//  - A Frame owns its bytes (the SDK's host::Frame, moved out of the SDK's queue,
//    not copied). Its numpy arrays point into those bytes (zero-copy) and hold the
//    Frame as their base object, so an array stays valid after the Frame, its
//    Subscription and its Device are gone. The arrays are read-only (several
//    arrays share the one buffer): .copy() one to draw into it.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <condition_variable>
#include <deque>
#include <mutex>
#include <set>

#include "common.h"
#include "depthcue/host/device.h"
#include "depthcue/host/frame_file.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/discovery.h"
#include "depthcue/protocol/version.h"
#include "depthcue/stereo/calibration_file.h"
#include "types.h"

namespace depthcue::python {

using std::chrono::milliseconds;

namespace {

// str, bytes or os.PathLike -> a path (TypeError from os.fspath otherwise).
std::string fspath(const py::object& o) {
  py::object p = py::module_::import("os").attr("fspath")(o);
  if (py::isinstance<py::bytes>(p)) return p.cast<std::string>();
  return p.cast<std::string>();
}

// --- events: the SDK's callback fills this queue, Device.next_event() empties it ---
class EventQueue {
 public:
  static constexpr std::size_t kMaxEvents = 1024;  // as the SDK's own callback queue: oldest dropped
  void push(const protocol::Event& e) {
    std::lock_guard<std::mutex> lock(mu_);
    if (closed_) return;
    if (q_.size() >= kMaxEvents) {
      q_.pop_front();
      ++dropped_;
    }
    q_.push_back(e);
    cv_.notify_all();
  }
  // Waits at most `slice`; true with *out, or false (none, or closed and empty).
  bool pop(protocol::Event* out, milliseconds slice) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, slice, [&] { return !q_.empty() || closed_; });
    if (q_.empty()) return false;
    *out = std::move(q_.front());
    q_.pop_front();
    return true;
  }
  void close() {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
    cv_.notify_all();
  }
  bool closed_and_empty() {
    std::lock_guard<std::mutex> lock(mu_);
    return closed_ && q_.empty();
  }
  std::uint64_t dropped() {
    std::lock_guard<std::mutex> lock(mu_);
    return dropped_;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<protocol::Event> q_;
  std::uint64_t dropped_ = 0;
  bool closed_ = false;
};

class PyDevice;
// Every PyDevice alive, for the atexit handler that closes them before Python
// finalizes: a Device that a (daemon) thread still holds at the end would keep
// its SDK threads running into the process's exit.
std::mutex g_live_mu;
std::set<PyDevice*> g_live;

// Thread-safety: every method may be called from any Python thread.
class PyDevice {
 public:
  PyDevice(std::unique_ptr<host::Device> dev, std::string uri, std::shared_ptr<EventQueue> events)
      : uri_(std::move(uri)), events_(std::move(events)), dev_(std::move(dev)) {
    std::lock_guard<std::mutex> lock(g_live_mu);
    g_live.insert(this);
  }
  // The SDK's Device is destroyed with the GIL held: no SDK thread waits on Python.
  ~PyDevice() {
    {
      std::lock_guard<std::mutex> lock(g_live_mu);
      g_live.erase(this);
    }
    close();
  }

  std::shared_ptr<host::Device> get() const {
    std::lock_guard<std::mutex> lock(mu_);
    if (!dev_) fail(StatusCode::kFailedPrecondition, "the device " + uri_ + " is closed");
    return dev_;
  }
  /// Returns the SDK's Device as a weak pointer: it lives on while a call in
  /// another thread still holds it, and is gone when that call returns.
  std::weak_ptr<host::Device> close() {
    std::shared_ptr<host::Device> d;
    {
      std::lock_guard<std::mutex> lock(mu_);
      d.swap(dev_);
    }
    std::weak_ptr<host::Device> w = d;
    d.reset();  // joins the SDK's threads (unless a call in another thread still holds it)
    events_->close();
    return w;
  }
  bool closed() const {
    std::lock_guard<std::mutex> lock(mu_);
    return !dev_;
  }
  const std::string& uri() const { return uri_; }
  EventQueue& events() { return *events_; }

 private:
  std::string uri_;
  std::shared_ptr<EventQueue> events_;
  mutable std::mutex mu_;
  std::shared_ptr<host::Device> dev_;
};

// Python's atexit, before it finalizes (common.h, ExitState): closes every Device
// still open (their subscriptions end, their waiters wake) and waits, without the
// GIL, until every thread has left the binding's waits and every call another
// thread had under way has let go of its SDK Device, so that no thread takes the
// GIL back during finalization and no SDK thread runs into the process's exit.
// Bounded at 10 s (a long render in another thread may outlast it).
void close_all_devices() {
  g_exit.exiting.store(true);
  PyThreadState* state = PyEval_SaveThread();
  std::vector<std::weak_ptr<host::Device>> closing;
  {
    std::lock_guard<std::mutex> lock(g_live_mu);
    for (PyDevice* d : g_live) closing.push_back(d->close());
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  auto done = [&] {
    if (g_exit.inside.load() > 0) return false;
    for (const auto& w : closing)
      if (!w.expired()) return false;
    return true;
  };
  while (!done() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(milliseconds(5));
  PyEval_RestoreThread(state);
}

// Runs `f(device)` without the GIL and raises its Status.
template <typename F>
void call(const PyDevice& self, F&& f) {
  auto d = self.get();
  Status s;
  {
    NoGil nogil;
    s = f(*d);
  }
  check(s);
}

struct PyFrame {
  host::Frame frame;
};

struct PySubscription {
  std::shared_ptr<host::Subscription> sub;
};

// One assignment's value as the CLI's text: bool on/off as true/false, numbers as
// Python prints them (nan, inf included: the device judges ranges), a list of
// numbers comma-separated (contrast.gamma), a str as it is.
// A number's text: an int as it is, a float as Python prints it.
bool number_text(const py::handle& v, std::string* out) {
  if (py::isinstance<py::bool_>(v)) return false;
  if (py::isinstance<py::int_>(v)) {
    *out = py::str(py::int_(py::reinterpret_borrow<py::object>(v))).cast<std::string>();  // an IntEnum as its number
    return true;
  }
  if (py::isinstance<py::float_>(v)) {
    *out = py::repr(py::float_(py::reinterpret_borrow<py::object>(v))).cast<std::string>();
    return true;
  }
  return false;
}

std::string value_text(const std::string& path, const py::handle& value) {
  // numpy's scalars and arrays as the Python values they hold (tolist()).
  py::object v = py::reinterpret_borrow<py::object>(value);
  if (py::hasattr(v, "dtype") && py::hasattr(v, "tolist")) v = v.attr("tolist")();
  std::string t;
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (number_text(v, &t)) return t;
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    std::string out;
    for (const auto& x : v) {
      if (!number_text(x, &t))
        throw py::type_error(path + ": a list value holds numbers only, not " +
                             py::str(py::type::of(x).attr("__name__")).cast<std::string>());
      out += (out.empty() ? "" : ",") + t;
    }
    return out;
  }
  throw py::type_error(path + ": the value must be a bool, a number, a str or a list of numbers, not " +
                       py::str(py::type::of(v).attr("__name__")).cast<std::string>());
}

}  // namespace

/// The assignments of Device.set() and render() ("PATH=VALUE" strings and
/// {PATH: value} mappings) as one update, parsed as the CLI parses them.
protocol::ConfigUpdate parse_assignments(const py::args& assignments) {
  protocol::ConfigUpdate u;
  for (const auto& a : assignments) {
    if (py::isinstance<py::str>(a)) {
      check(protocol::parse_assignment(a.cast<std::string>(), &u));
    } else if (py::isinstance<py::dict>(a)) {
      for (const auto& kv : a.cast<py::dict>()) {
        if (!py::isinstance<py::str>(kv.first)) throw py::type_error("a configuration path must be a str");
        const std::string path = kv.first.cast<std::string>();
        check(protocol::parse_assignment(path + "=" + value_text(path, kv.second), &u));
      }
    } else {
      throw py::type_error("an assignment is a 'PATH=VALUE' str or a {PATH: value} dict, not " +
                           py::str(py::type::of(a).attr("__name__")).cast<std::string>());
    }
  }
  return u;
}

namespace {

namespace pb = google::protobuf;

py::object typed(const py::handle& j, const pb::FieldDescriptor* f, const protocol::DeviceConfig& c,
                 const std::string& path);

// The configuration's JSON (protobuf's mapping, as `depthcue-ctl get --json`
// prints it) with Python types taken from the schema: a float field is a float
// (JSON prints 5.0 as 5), a 64-bit integer an int (JSON has it as a string), an
// enumeration the name set() takes ("distance", as get_value_text gives it, not
// JSON's "FOCUS_MODE_DISTANCE").
py::object typed_message(const py::handle& j, const pb::Descriptor* d, const protocol::DeviceConfig& c,
                         const std::string& prefix) {
  if (!py::isinstance<py::dict>(j)) return py::reinterpret_borrow<py::object>(j);
  py::dict out;
  for (const auto& kv : py::reinterpret_borrow<py::dict>(j)) {
    const std::string key = kv.first.cast<std::string>();
    const pb::FieldDescriptor* f = d->FindFieldByName(key);
    out[kv.first] = f ? typed(kv.second, f, c, prefix.empty() ? key : prefix + "." + key)
                      : py::reinterpret_borrow<py::object>(kv.second);
  }
  return std::move(out);
}

py::object typed_scalar(const py::handle& v, const pb::FieldDescriptor* f, const protocol::DeviceConfig& c,
                        const std::string& path) {
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      return py::float_(py::reinterpret_borrow<py::object>(v));  // also "NaN", "Infinity"
    case pb::FieldDescriptor::CPPTYPE_INT32:
    case pb::FieldDescriptor::CPPTYPE_INT64:
    case pb::FieldDescriptor::CPPTYPE_UINT32:
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      return py::int_(py::reinterpret_borrow<py::object>(v));
    case pb::FieldDescriptor::CPPTYPE_ENUM:
      if (!f->is_repeated()) {
        std::string text;
        if (protocol::get_value_text(c, path, &text).is_ok()) return py::str(text);
      }
      break;
    default:
      break;
  }
  return py::reinterpret_borrow<py::object>(v);
}

py::object typed(const py::handle& j, const pb::FieldDescriptor* f, const protocol::DeviceConfig& c,
                 const std::string& path) {
  const bool message = f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE;
  if (f->is_repeated() && py::isinstance<py::list>(j)) {
    py::list out;
    for (const auto& x : j)
      out.append(message ? typed_message(x, f->message_type(), c, path) : typed_scalar(x, f, c, path));
    return std::move(out);
  }
  return message ? typed_message(j, f->message_type(), c, path) : typed_scalar(j, f, c, path);
}

py::object config_dict(const protocol::DeviceConfig& c) {
  return typed_message(json_to_python(protocol::to_json(c, false)), v1::Configuration::descriptor(), c, "");
}

// The value at `path` of a configuration (a leaf, a group as a dict, None for
// an absent calibration); an unknown path raises NotFound naming it.
py::object value_at(const protocol::DeviceConfig& c, const std::string& path) {
  std::string text;
  check(protocol::get_value_text(c, path, &text));
  py::object j = config_dict(c);
  std::size_t start = 0;
  while (start < path.size()) {
    const auto dot = path.find('.', start);
    const std::string key = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!py::isinstance<py::dict>(j) || !j.cast<py::dict>().contains(key)) return py::none();  // an absent calibration
    j = j[py::str(key)];
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return j;
}

py::array frame_array(py::object self_obj) {
  PyFrame& self = self_obj.cast<PyFrame&>();
  const host::Frame& f = self.frame;
  const protocol::FrameMeta& m = f.meta;
  const py::ssize_t h = m.height_px, w = m.width_px;
  py::array a;
  if (m.codec == protocol::Codec::kRaw) {
    const py::ssize_t stride = m.row_stride_bytes;
    const int bpp = protocol::bytes_per_pixel(m.pixel_format);
    if (h > 0 && static_cast<std::size_t>((h - 1) * stride + w * bpp) > f.payload.size())
      fail(StatusCode::kInternal, "frame " + std::to_string(m.output_sequence) + ": its payload (" +
                                      std::to_string(f.payload.size()) + " bytes) is smaller than its header says");
    void* data = const_cast<std::uint8_t*>(f.payload.data());
    switch (m.pixel_format) {
      case protocol::PixelFormat::kRgb8:
        a = py::array(py::dtype::of<std::uint8_t>(), {h, w, py::ssize_t(3)}, {stride, py::ssize_t(3), py::ssize_t(1)},
                      data, self_obj);
        break;
      case protocol::PixelFormat::kGray8:
        a = py::array(py::dtype::of<std::uint8_t>(), {h, w}, {stride, py::ssize_t(1)}, data, self_obj);
        break;
      case protocol::PixelFormat::kDisparityF32:
        a = py::array(py::dtype::of<float>(), {h, w}, {stride, py::ssize_t(4)}, data, self_obj);
        break;
    }
  } else {
    // An encoded frame: decoded by the SDK into an image this array then owns.
    if (m.stream == protocol::StreamKind::kDisparity)
      fail(StatusCode::kInvalidArgument,
           "a disparity frame is raw only; this one's codec is " + std::string(protocol::to_string(m.codec)));
    auto img = std::make_unique<ImageU8>();
    Status s;
    {
      NoGil nogil;
      s = f.to_rgb(img.get());
    }
    check(s);
    const py::ssize_t iw = img->width(), ih = img->height(), istride = img->stride();
    std::uint8_t* data = img->row(0);
    py::capsule owner(img.release(), [](void* p) { delete static_cast<ImageU8*>(p); });
    a = py::array(py::dtype::of<std::uint8_t>(), {ih, iw, py::ssize_t(3)}, {istride, py::ssize_t(3), py::ssize_t(1)},
                  data, owner);
  }
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

// USB hotplug as Python reads it: the SDK's watcher thread pushes, next() pops.
class UsbEventQueue {
 public:
  void push(host::UsbCameraEventKind k, const host::UsbCamera& c) {
    std::lock_guard<std::mutex> lock(mu_);
    if (q_.size() >= EventQueue::kMaxEvents) q_.pop_front();
    q_.emplace_back(k, c);
    cv_.notify_all();
  }
  bool pop(std::pair<host::UsbCameraEventKind, host::UsbCamera>* out, milliseconds slice) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, slice, [&] { return !q_.empty(); });
    if (q_.empty()) return false;
    *out = std::move(q_.front());
    q_.pop_front();
    return true;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::pair<host::UsbCameraEventKind, host::UsbCamera>> q_;
};

struct PyUsbWatcher {
  std::shared_ptr<UsbEventQueue> queue = std::make_shared<UsbEventQueue>();
  std::unique_ptr<host::UsbCameraWatcher> watcher;
};

struct Discovered {
  std::string uri, transport, model, name, protocol, reply_from;
  std::string serial, description, open_error;
  int vendor_id = 0, product_id = 0;
  bool accessible = true;
};

}  // namespace

void bind_device(py::module_& m) {
  py::module_::import("atexit").attr("register")(py::cpp_function(&close_all_devices));
  // --- picture watch limits ---
  py::class_<host::PictureWatchOptions>(m, "PictureWatch",
                                        "Limits of the frozen, late and stalled events (docs/SDK.md); 0 switches "
                                        "a check off. Checked by connect() and Device.set_picture_watch().")
      .def(py::init([](int frozen_frames, int frozen_after_ms, int late_after_ms, int late_clear_frames,
                       int stalled_after_ms, const std::string& clock) {
             host::PictureWatchOptions o;
             o.frozen_frames = frozen_frames;
             o.frozen_after = milliseconds(frozen_after_ms);
             o.late_after = milliseconds(late_after_ms);
             o.late_clear_frames = late_clear_frames;
             o.stalled_after = milliseconds(stalled_after_ms);
             if (clock == "estimated") o.clock = host::DeviceClock::kEstimated;
             else if (clock == "synchronised") o.clock = host::DeviceClock::kSynchronised;
             else fail(StatusCode::kInvalidArgument, "picture_watch.clock = '" + clock + "': 'estimated' or 'synchronised'");
             check(host::validate(o));
             return o;
           }),
           py::arg("frozen_frames") = 3, py::arg("frozen_after_ms") = 500, py::arg("late_after_ms") = 200,
           py::arg("late_clear_frames") = 3, py::arg("stalled_after_ms") = 500, py::arg("clock") = "estimated")
      .def_readonly("frozen_frames", &host::PictureWatchOptions::frozen_frames)
      .def_property_readonly("frozen_after_ms", [](const host::PictureWatchOptions& o) { return o.frozen_after.count(); })
      .def_property_readonly("late_after_ms", [](const host::PictureWatchOptions& o) { return o.late_after.count(); })
      .def_readonly("late_clear_frames", &host::PictureWatchOptions::late_clear_frames)
      .def_property_readonly("stalled_after_ms", [](const host::PictureWatchOptions& o) { return o.stalled_after.count(); })
      .def_property_readonly("clock", [](const host::PictureWatchOptions& o) {
        return std::string(o.clock == host::DeviceClock::kEstimated ? "estimated" : "synchronised");
      });

  // --- frames ---
  py::class_<PyFrame, std::shared_ptr<PyFrame>>(
      m, "Frame",
      "One received frame: its header and its bytes. payload gives the bytes as they came (raw "
      "rows, or the JPEG file), to_numpy() (and numpy.asarray(frame)) the image. A Frame owns its "
      "bytes: it and its arrays stay valid after its subscription ended and its device closed.")
      .def_property_readonly("header", [](PyFrame& f) -> const protocol::FrameMeta& { return f.frame.meta; },
                             py::return_value_policy::reference_internal, "FrameHeader")
      .def_property_readonly(
          "payload",
          [](py::object self) {
            PyFrame& f = self.cast<PyFrame&>();
            py::array a(py::dtype::of<std::uint8_t>(), {static_cast<py::ssize_t>(f.frame.payload.size())},
                        {py::ssize_t(1)}, f.frame.payload.data(), self);
            a.attr("setflags")(py::arg("write") = false);
            return a;
          },
          "the bytes as they came: a read-only 1-D uint8 array into the frame (no copy; .tobytes() "
          "copies them)")
      .def("to_numpy", &frame_array,
           "The frame as a read-only numpy array: raw RGB8 (H, W, 3) uint8 and gray8 (H, W) uint8, "
           "raw disparity (H, W) float32 (px, < 0 missing), all pointing into the frame's bytes "
           "(zero-copy; the array's base keeps the frame alive); an encoded image is decoded to "
           "(H, W, 3) uint8 (the array owns the decoded image). Raises InvalidArgument for an encoded "
           "disparity, Unavailable for JPEG in an SDK without libjpeg-turbo.")
      .def(
          "__array__",
          [](py::object self, py::object dtype, py::object copy) {
            py::object a = frame_array(self);
            if (!dtype.is_none()) a = a.attr("astype")(dtype);
            return a;
          },
          py::arg("dtype") = py::none(), py::arg("copy") = py::none())
      .def_property_readonly("receive_time_unix_ns", [](const PyFrame& f) { return f.frame.receive_time_unix_ns; },
                             "when its last byte arrived (host clock)")
      .def_property_readonly("device_clock_offset_ns", [](const PyFrame& f) { return f.frame.device_clock_offset_ns; },
                             "host clock - device clock, ns, as the SDK maps the device's timestamps")
      .def("transport_ms", [](const PyFrame& f) { return f.frame.transport_ms(); },
           "device send start -> last byte here, ms (clocks synchronised: loopback)")
      .def("end_to_end_ms", [](const PyFrame& f) { return f.frame.end_to_end_ms(); },
           "capture -> last byte here, ms (clocks synchronised: loopback)")
      .def("age_ms", [](const PyFrame& f) { return f.frame.age_ms(); },
           "exposure (mapped onto the host clock) -> last byte here, ms: what 'late' compares")
      .def("stage_ms", [](const PyFrame& f, const std::string& name) { return f.frame.stage_ms(name); }, py::arg("name"),
           "a device stage's duration, ms (-1 if the frame has none)")
      .def(
          "save",
          [](const PyFrame& f, const py::object& path) {
            const std::string p = fspath(path);
            Status s;
            {
              NoGil nogil;
              s = host::write_frame(f.frame, p);
            }
            check(s);
          },
          py::arg("path"),
          "Writes the frame by the file's extension: .jpg (a JPEG frame as it came), .ppm, .png, .pfm "
          "(disparity). All or nothing; errors name the file.")
      .def("__repr__", [](const PyFrame& f) {
        const auto& h = f.frame.meta;
        return "Frame(" + std::string(protocol::to_string(h.stream)) + " " + std::to_string(h.width_px) + "x" +
               std::to_string(h.height_px) + " " + protocol::to_string(h.codec) + ", capture_sequence " +
               std::to_string(h.capture_sequence) + ", " + std::to_string(f.frame.payload.size()) + " bytes)";
      });

  // --- subscriptions ---
  py::class_<PySubscription>(m, "Subscription",
                             "A live stream of frames (Device.subscribe()). Iterate it, or call next(); "
                             "cancel() (or leaving its `with` block) ends it. Thread-safe.")
      .def(
          "next",
          [](PySubscription& self, std::optional<double> timeout_s) -> std::shared_ptr<PyFrame> {
            const milliseconds total = timeout_s ? to_ms(*timeout_s, "timeout") : milliseconds(-1);
            auto frame = std::make_shared<PyFrame>();
            auto sub = self.sub;
            bool got = false;
            wait_in_slices(total, [&](milliseconds slice) {
              got = sub->next(&frame->frame, slice);
              return got || sub->ended();
            });
            if (!got) return nullptr;
            return frame;
          },
          py::arg("timeout") = py::none(),
          "The next frame, waiting at most `timeout` seconds (None: until one comes or the subscription "
          "ends), with the GIL released; None when none came in time or the subscription has ended "
          "(see ended). Ctrl-C interrupts the wait.")
      .def("__iter__", [](py::object self) { return self; })
      .def("__next__",
           [](PySubscription& self) -> std::shared_ptr<PyFrame> {
             auto frame = std::make_shared<PyFrame>();
             auto sub = self.sub;
             bool got = false;
             wait_in_slices(milliseconds(-1), [&](milliseconds slice) {
               got = sub->next(&frame->frame, slice);
               return got || sub->ended();
             });
             if (!got) throw py::stop_iteration();
             return frame;
           })
      .def_property_readonly("ended", [](const PySubscription& s) { return s.sub->ended(); },
                             "the device ended it (max_frames delivered), it was cancelled, or its Device closed")
      .def_property_readonly("received", [](const PySubscription& s) { return s.sub->received(); })
      .def_property_readonly("dropped_on_host", [](const PySubscription& s) { return s.sub->dropped_on_host(); },
                             "frames lost because the application read too slowly")
      .def_property_readonly("id", [](const PySubscription& s) { return s.sub->id(); },
                             "the SDK's number: the subscription_id of its frozen, late and stalled events")
      .def_property_readonly("frozen", [](const PySubscription& s) { return s.sub->frozen(); })
      .def_property_readonly("late", [](const PySubscription& s) { return s.sub->late(); })
      .def_property_readonly("stalled", [](const PySubscription& s) { return s.sub->stalled(); })
      .def_property_readonly(
          "options",
          [](const PySubscription& s) {
            const auto& o = s.sub->options();
            py::dict d;
            d["stream"] = protocol::to_string(o.stream);
            d["codec"] = protocol::to_string(o.codec);
            d["jpeg_quality"] = o.jpeg_quality;
            d["max_rate_fps"] = o.max_rate_fps;
            d["queue_depth"] = o.queue_depth;
            d["max_frames"] = o.max_frames;
            return d;
          },
          "the options as the device accepted them (defaults resolved)")
      .def(
          "cancel",
          [](PySubscription& s) {
            NoGil nogil;
            s.sub->cancel();
          },
          "Ends the subscription now: next() returns None from then on (frames received and not yet "
          "taken are dropped); the frames already taken stay valid.")
      .def("__enter__", [](py::object self) { return self; })
      .def("__exit__", [](PySubscription& s, py::args) {
        NoGil nogil;
        s.sub->cancel();
      });

  // --- the device ---
  py::class_<PyDevice>(m, "Device",
                       "A connection to one depthcue camera (connect()). Reconnects by itself and restores "
                       "its subscriptions. Thread-safe; blocking calls release the GIL. close() (or leaving "
                       "its `with` block) ends it; any later call raises FailedPrecondition.")
      .def_property_readonly("uri", &PyDevice::uri)
      .def_property_readonly("closed", &PyDevice::closed)
      .def_property_readonly("info", [](const PyDevice& d) { return d.get()->info(); },
                             "DeviceInfo as last seen (handshake and get_info at connect and reconnect)")
      .def("get_info",
           [](const PyDevice& self) {
             protocol::DeviceInfo i;
             call(self, [&](host::Device& d) { return d.get_info(&i); });
             return i;
           },
           "Asks the device now (PermissionDenied for a connection without a role).")
      .def_property_readonly(
          "role", [](const PyDevice& d) { return std::string(protocol::to_string(d.get()->role())); },
          "'installer', 'viewer' or 'none': what this connection may do")
      .def_property_readonly("state", [](const PyDevice& d) { return std::string(host::to_string(d.get()->state())); },
                             "'connected', 'reconnecting', 'failed' or 'closed'")
      .def_property_readonly("last_error", [](const PyDevice& d) { return d.get()->last_error(); })
      .def_property_readonly("reconnects", [](const PyDevice& d) { return d.get()->reconnects(); })
      // configuration
      .def(
          "get",
          [](const PyDevice& self, const std::string& path) {
            protocol::DeviceConfig c;
            call(self, [&](host::Device& d) { return d.get_config(&c); });
            if (path.empty()) return config_dict(c);
            return value_at(c, path);
          },
          py::arg("path") = "",
          "The value at a dotted path ('focus.distance_m' -> 5.0, 'dof' -> a dict of the group, "
          "'calibration' -> None when none is installed), as `depthcue-ctl get --json` gives it but typed "
          "by the schema (a float field is a float) and an enumeration as the name set() takes "
          "('distance'); no path: the whole configuration as a dict. An unknown path raises NotFound "
          "naming it.")
      .def(
          "get_config",
          [](const PyDevice& self) {
            protocol::DeviceConfig c;
            std::uint64_t gen = 0;
            call(self, [&](host::Device& d) { return d.get_config(&c, &gen); });
            return py::make_tuple(config_dict(c), gen);
          },
          "(configuration as a dict, generation): the generation for set(..., if_generation=).")
      .def(
          "set",
          [](const PyDevice& self, const py::args& assignments, std::optional<std::uint64_t> if_generation) {
            protocol::ConfigUpdate u = parse_assignments(assignments);
            if (u.paths.empty()) fail(StatusCode::kInvalidArgument, "set: no assignment given");
            if (if_generation) u.if_generation = *if_generation;
            std::uint64_t gen = 0;
            std::vector<std::string> changed;
            protocol::DeviceConfig after;
            call(self, [&](host::Device& d) { return d.set_config(u, &after, &gen, &changed); });
            py::dict r;
            r["generation"] = gen;
            r["changed"] = changed;
            return r;
          },
          py::arg("if_generation") = py::none(),
          "set('focus.distance_m=3', 'dof.aperture_mm=8') or set({'focus.distance_m': 3, "
          "'contrast.gamma': [1.5, 1.5]}): one update, parsed and validated as `depthcue-ctl set` does "
          "(the device judges it as a whole; a refusal changes nothing and raises InvalidArgument naming "
          "the field). With if_generation, Aborted when someone changed the configuration since. Returns "
          "{'generation': N, 'changed': [paths]}.")
      .def(
          "set_focus_distance_m",
          [](const PyDevice& self, float metres) { call(self, [&](host::Device& d) { return d.set_focus_distance_m(metres); }); },
          py::arg("metres"))
      .def(
          "set_focus_disparity_px",
          [](const PyDevice& self, float px) { call(self, [&](host::Device& d) { return d.set_focus_disparity_px(px); }); },
          py::arg("px"))
      .def(
          "set_focus_nearest",
          [](const PyDevice& self, std::optional<std::array<float, 4>> roi) {
            std::optional<FocusRoi> r;
            if (roi) r = FocusRoi{(*roi)[0], (*roi)[1], (*roi)[2], (*roi)[3]};
            call(self, [&](host::Device& d) { return d.set_focus_nearest(r); });
          },
          py::arg("roi") = py::none(),
          "Focus on the nearest obstacle in the region of interest (x, y, w, h as fractions of the "
          "image; None keeps the device's).")
      .def(
          "get_focus",
          [](const PyDevice& self) {
            protocol::FocusStatus f;
            call(self, [&](host::Device& d) { return d.get_focus(&f); });
            return f;
          },
          "FocusStatus: where the device focuses now and why.")
      .def(
          "set_effect",
          [](const PyDevice& self, const std::string& effect, bool on) {
            call(self, [&](host::Device& d) { return d.set_effect(effect, on); });
          },
          py::arg("effect"), py::arg("on"), "'dof', 'contrast', 'usm' or 'desat' on or off.")
      .def(
          "save",
          [](const PyDevice& self) {
            std::string path;
            call(self, [&](host::Device& d) { return d.save(&path); });
            return path;
          },
          "Saves the running configuration on the device; returns where.")
      .def(
          "reset",
          [](const PyDevice& self) {
            std::uint64_t gen = 0;
            call(self, [&](host::Device& d) { return d.reset(&gen); });
            return gen;
          },
          "Replaces the running configuration by the defaults (not saved; the calibration stays); "
          "returns the generation.")
      // calibration
      .def(
          "get_calibration",
          [](const PyDevice& self) -> std::optional<stereo::StereoCalibration> {
            std::optional<stereo::StereoCalibration> c;
            call(self, [&](host::Device& d) { return d.get_calibration(&c); });
            return c;
          },
          "The installed Calibration, or None.")
      .def(
          "set_calibration",
          [](const PyDevice& self, const py::object& calibration) {
            stereo::StereoCalibration c;
            if (py::isinstance<stereo::StereoCalibration>(calibration)) {
              c = calibration.cast<stereo::StereoCalibration>();
            } else {
              const std::string path = fspath(calibration);
              check(stereo::read_calibration_file(path, &c));
            }
            std::uint64_t gen = 0;
            call(self, [&](host::Device& d) { return d.set_calibration(c, &gen); });
            return gen;
          },
          py::arg("calibration"),
          "Installs a Calibration (or the file at a path, read here) in place of any other; the device "
          "checks it against its camera (InvalidArgument naming the field, e.g. 'calibration.width = 640 "
          "is not the camera's width ...'). Not saved until save(). Returns the generation.")
      .def(
          "clear_calibration",
          [](const PyDevice& self) {
            std::uint64_t gen = 0;
            call(self, [&](host::Device& d) { return d.clear_calibration(&gen); });
            return gen;
          },
          "Removes the installed calibration (not saved until save()). Returns the generation.")
      // statistics, events
      .def(
          "statistics",
          [](const PyDevice& self) {
            protocol::Statistics s;
            call(self, [&](host::Device& d) { return d.get_statistics(&s); });
            return s;
          },
          "The device's Statistics (the GIL is released while waiting for them).")
      .def(
          "next_event",
          [](PyDevice& self, std::optional<double> timeout_s) -> std::optional<protocol::Event> {
            if (self.closed())
              fail(StatusCode::kFailedPrecondition, "the device " + self.uri() + " is closed");
            const milliseconds total = timeout_s ? to_ms(*timeout_s, "timeout") : milliseconds(-1);
            protocol::Event e;
            bool got = false;
            EventQueue& q = self.events();
            wait_in_slices(total, [&](milliseconds slice) {
              got = q.pop(&e, slice);
              return got || q.closed_and_empty();
            });
            if (!got) return std::nullopt;
            return e;
          },
          py::arg("timeout") = py::none(),
          "The next Event (the device's, and the picture watch's frozen, late, stalled), waiting at "
          "most `timeout` seconds (None: until one comes) with the GIL released; None if none came. "
          "Events wait in a queue from connect() on (1024 at most, the oldest dropped: "
          "events_dropped).")
      .def_property_readonly("events_dropped", [](PyDevice& d) { return d.events().dropped(); })
      .def(
          "set_picture_watch",
          [](const PyDevice& self, const host::PictureWatchOptions& o) {
            call(self, [&](host::Device& d) { return d.set_picture_watch(o); });
          },
          py::arg("watch"), "New limits for the frozen, late and stalled events (every watch starts afresh).")
      .def_property_readonly("picture_watch", [](const PyDevice& d) { return d.get()->picture_watch(); })
      // streams
      .def(
          "subscribe",
          [](const PyDevice& self, const std::string& stream, const std::string& codec, int jpeg_quality,
             float max_rate_fps, int queue_depth, std::uint32_t max_frames, int host_queue_depth) {
            protocol::SubscribeOptions o;
            check(protocol::parse_stream_kind(stream, &o.stream));
            check(protocol::parse_codec(codec, &o.codec));
            o.jpeg_quality = jpeg_quality;
            o.max_rate_fps = max_rate_fps;
            o.queue_depth = queue_depth;
            o.max_frames = max_frames;
            if (host_queue_depth < 1 || host_queue_depth > 1024)
              fail(StatusCode::kInvalidArgument,
                   "subscribe.host_queue_depth = " + std::to_string(host_queue_depth) + " is out of range [1, 1024]");
            auto d = self.get();
            Status s;
            std::unique_ptr<host::Subscription> sub;
            {
              NoGil nogil;
              sub = d->subscribe(o, &s, host_queue_depth);
            }
            if (!sub) check(s.is_ok() ? Status(StatusCode::kInternal, "subscribe failed") : s);
            PySubscription r;
            r.sub = std::move(sub);
            return r;
          },
          py::arg("stream") = "enhanced", py::arg("codec") = "raw", py::kw_only(), py::arg("jpeg_quality") = 0,
          py::arg("max_rate_fps") = 0.0f, py::arg("queue_depth") = 0, py::arg("max_frames") = 0,
          py::arg("host_queue_depth") = 4,
          "A Subscription to `stream` ('enhanced', 'raw_left', 'disparity') in `codec` ('raw', 'jpeg'; "
          "what the device offers: info.capabilities.codecs). jpeg_quality [1, 100] (0: 85), max_rate_fps "
          "(0: every frame), queue_depth [1, 16] on the device (0: 2), max_frames (0: unlimited), "
          "host_queue_depth frames kept here (latest wins). Bad options raise InvalidArgument naming the "
          "field.")
      .def(
          "snapshot",
          [](const PyDevice& self, const std::string& stream, const std::string& codec, double timeout_s,
             int jpeg_quality) {
            protocol::StreamKind k;
            protocol::Codec c;
            check(protocol::parse_stream_kind(stream, &k));
            check(protocol::parse_codec(codec, &c));
            const milliseconds t = to_ms(timeout_s, "timeout");
            auto f = std::make_shared<PyFrame>();
            call(self, [&](host::Device& d) { return d.snapshot(k, c, &f->frame, t, jpeg_quality); });
            return f;
          },
          py::arg("stream") = "enhanced", py::arg("codec") = "raw", py::kw_only(), py::arg("timeout") = 5.0,
          py::arg("jpeg_quality") = 0, "The next Frame of a stream, once (Timeout if none comes in time).")
      .def(
          "close",
          [](PyDevice& d) {
            NoGil nogil;  // the SDK's threads are joined: other Python threads run meanwhile
            d.close();
          },
          "Disconnects (the SDK's threads stop; subscriptions end; frames stay valid). Idempotent.")
      .def("__enter__", [](py::object self) { return self; })
      .def("__exit__", [](PyDevice& d, py::args) {
        NoGil nogil;
        d.close();
      })
      .def("__repr__", [](const PyDevice& d) {
        return "Device(" + d.uri() + (d.closed() ? ", closed" : "") + ")";
      });

  m.def(
      "connect",
      [](const std::string& uri, const py::object& credentials_file, const std::string& client_name, bool reconnect,
         double connect_timeout, double request_timeout, std::optional<host::PictureWatchOptions> picture_watch) {
        host::ConnectOptions o;
        o.client_name = client_name;
        o.reconnect = reconnect;
        o.connect_timeout = to_ms(connect_timeout, "connect_timeout");
        o.request_timeout = to_ms(request_timeout, "request_timeout");
        if (!credentials_file.is_none()) o.credentials_file = fspath(credentials_file);
        if (picture_watch) o.picture_watch = *picture_watch;
        auto events = std::make_shared<EventQueue>();
        Status s;
        std::unique_ptr<host::Device> dev;
        {
          NoGil nogil;
          dev = host::Device::connect(uri, o, &s);
          // Before any event can come: from here on every event is queued.
          if (dev) dev->set_event_callback([events](const protocol::Event& e) { events->push(e); });
        }
        if (!dev) check(s.is_ok() ? Status(StatusCode::kInternal, "connect failed") : s);
        return std::make_unique<PyDevice>(std::move(dev), uri, events);
      },
      py::arg("uri"), py::kw_only(), py::arg("credentials_file") = py::none(),
      py::arg("client_name") = "depthcue-python", py::arg("reconnect") = true, py::arg("connect_timeout") = 2.0,
      py::arg("request_timeout") = 5.0, py::arg("picture_watch") = py::none(),
      "Connects to a camera at 'tcp://HOST:PORT', 'usb://VID:PID' or 'usb://serial/SERIAL' and performs "
      "the handshake, with the GIL released. credentials_file: a file of `depthcue-ctl credentials "
      "create` (mode 0600; docs/SECURITY.md); none: the role the device gives unauthenticated "
      "connections. Raises Unavailable (refused, unreachable, USB in use or not built), Timeout, "
      "NotFound (unknown host, no such USB device), FailedPrecondition (protocol version mismatch), "
      "InvalidArgument (the address), PermissionDenied (refused credentials, a file others may read).");

  // --- discovery ---
  py::class_<Discovered>(m, "DiscoveredDevice", "A camera found by discover(): connect(d.uri) reaches it.")
      .def_readonly("uri", &Discovered::uri)
      .def_readonly("transport", &Discovered::transport, "'tcp' (answered the UDP probe) or 'usb' (attached)")
      .def_readonly("model", &Discovered::model)
      .def_readonly("name", &Discovered::name)
      .def_readonly("protocol", &Discovered::protocol, "tcp: the protocol version it answered with")
      .def_readonly("reply_from", &Discovered::reply_from, "tcp: the address the reply came from")
      .def_readonly("serial", &Discovered::serial, "usb: the serial number ('' if none)")
      .def_readonly("vendor_id", &Discovered::vendor_id, "usb")
      .def_readonly("product_id", &Discovered::product_id, "usb")
      .def_readonly("accessible", &Discovered::accessible, "usb: False if it could not be opened (open_error)")
      .def_readonly("open_error", &Discovered::open_error, "usb")
      .def_readonly("description", &Discovered::description, "one line")
      .def("__repr__", [](const Discovered& d) { return "DiscoveredDevice(" + d.uri + ", " + d.description + ")"; });
  m.def(
      "discover",
      [](const std::vector<std::string>& addresses, int port, double timeout_s, bool usb) {
        if (port < 1 || port > 65535)
          fail(StatusCode::kInvalidArgument, "discover.port = " + std::to_string(port) + " is out of range [1, 65535]");
        const milliseconds wait = to_ms(timeout_s, "timeout");
        std::vector<protocol::DiscoveredDevice> found;
        std::vector<host::UsbCamera> cams;
        Status s, u;
        {
          NoGil nogil;
          s = protocol::discover(addresses, static_cast<std::uint16_t>(port), wait, &found);
          if (usb && addresses.empty()) u = host::list_usb_cameras(&cams);
        }
        check(s);
        // No USB support in this SDK (or no USB here) leaves the network's answers.
        if (!u.is_ok() && u.code() != StatusCode::kUnavailable) check(u);
        std::vector<Discovered> out;
        for (const auto& d : found) {
          Discovered r;
          r.uri = d.control_uri;
          r.transport = "tcp";
          r.model = d.identity.model;
          r.name = d.identity.name;
          r.protocol = protocol::version_string(d.protocol_major, d.protocol_minor);
          r.reply_from = d.reply_from;
          r.description =
              d.control_uri + "  " + d.identity.model + "  \"" + d.identity.name + "\"  protocol " + r.protocol;
          out.push_back(std::move(r));
        }
        for (const auto& c : cams) {
          Discovered r;
          r.uri = c.uri;
          r.transport = "usb";
          r.model = c.product;
          r.serial = c.serial;
          r.vendor_id = c.vendor_id;
          r.product_id = c.product_id;
          r.accessible = c.accessible;
          r.open_error = c.open_error;
          r.description = c.description;
          out.push_back(std::move(r));
        }
        return out;
      },
      py::arg("addresses") = std::vector<std::string>{}, py::kw_only(), py::arg("port") = 7531,
      py::arg("timeout") = 1.0, py::arg("usb") = true,
      "Cameras that answer a UDP probe within `timeout` seconds (to each address 'HOST' or 'HOST:PORT', "
      "or the broadcast address when none is given; finding none is not an error), then, without "
      "addresses, the cameras attached over USB (when this SDK has USB support). The GIL is released "
      "while waiting.");
  py::class_<host::UsbCamera>(m, "UsbCamera", "A depthcue camera attached to this host's USB.")
      .def_readonly("uri", &host::UsbCamera::uri)
      .def_readonly("vendor_id", &host::UsbCamera::vendor_id)
      .def_readonly("product_id", &host::UsbCamera::product_id)
      .def_readonly("serial", &host::UsbCamera::serial)
      .def_readonly("manufacturer", &host::UsbCamera::manufacturer)
      .def_readonly("product", &host::UsbCamera::product)
      .def_readonly("port_path", &host::UsbCamera::port_path)
      .def_readonly("speed", &host::UsbCamera::speed)
      .def_readonly("accessible", &host::UsbCamera::accessible)
      .def_readonly("open_error", &host::UsbCamera::open_error)
      .def_readonly("description", &host::UsbCamera::description)
      .def("__repr__", [](const host::UsbCamera& c) { return "UsbCamera(" + c.description + ")"; });
  m.def(
      "list_usb_cameras",
      []() {
        std::vector<host::UsbCamera> cams;
        Status s;
        {
          NoGil nogil;
          s = host::list_usb_cameras(&cams);
        }
        check(s);
        return cams;
      },
      "Every depthcue camera attached over USB now (Unavailable in an SDK built without USB support).");

  py::class_<PyUsbWatcher>(m, "UsbWatcher",
                           "USB hotplug: depthcue cameras as they are plugged in and out. The SDK's "
                           "watcher thread fills a queue (1024 at most, oldest dropped) that next() reads.")
      .def(py::init([](bool report_present) {
             auto w = std::make_unique<PyUsbWatcher>();
             auto q = w->queue;
             Status s;
             {
               NoGil nogil;
               w->watcher = host::UsbCameraWatcher::start(
                   [q](host::UsbCameraEventKind k, const host::UsbCamera& c) { q->push(k, c); }, report_present, &s);
             }
             if (!w->watcher) check(s.is_ok() ? Status(StatusCode::kInternal, "no USB watcher") : s);
             return w;
           }),
           py::arg("report_present") = true,
           "Starts watching; with report_present the cameras attached now come first as 'arrived'. "
           "Raises Unavailable without USB support or hotplug (udev) here.")
      .def(
          "next",
          [](PyUsbWatcher& self, std::optional<double> timeout_s) -> std::optional<py::tuple> {
            if (!self.watcher) fail(StatusCode::kFailedPrecondition, "the USB watcher is closed");
            const milliseconds total = timeout_s ? to_ms(*timeout_s, "timeout") : milliseconds(-1);
            std::pair<host::UsbCameraEventKind, host::UsbCamera> e;
            bool got = false;
            auto q = self.queue;
            wait_in_slices(total, [&](milliseconds slice) {
              got = q->pop(&e, slice);
              return got;
            });
            if (!got) return std::nullopt;
            return py::make_tuple(std::string(host::to_string(e.first)), e.second);
          },
          py::arg("timeout") = py::none(),
          "The next change as ('arrived' or 'left', UsbCamera), waiting at most `timeout` seconds "
          "(None: until one comes) with the GIL released; None if none came.")
      .def("close",
           [](PyUsbWatcher& self) {
             NoGil nogil;
             self.watcher.reset();  // no callback runs after this
           },
           "Stops watching. Idempotent.")
      .def("__enter__", [](py::object self) { return self; })
      .def("__exit__", [](PyUsbWatcher& self, py::args) {
        NoGil nogil;
        self.watcher.reset();
      });
}

}  // namespace depthcue::python
