// depthcue Python bindings: the offline renderer (the depth-cue pipeline of
// depthcue/backends.h: numpy image + disparity + parameters -> numpy image) and
// writing images.
//
// The parameters are the configuration's dotted paths of the depth-cue stages
// (decomposition, refinement, focus, dof, contrast, usm, desat, camera), parsed
// as `depthcue-ctl set` parses them and validated as the device validates an
// update (protocol::apply_update on the defaults), so a value the device refuses
// is refused here with the same message.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cstring>
#include <mutex>

#include "common.h"
#include "depthcue/backends.h"
#include "depthcue/host/frame_file.h"
#include "depthcue/io/image_limits.h"
#include "depthcue/protocol/adapter.h"
#include "types.h"

namespace depthcue::python {

namespace {

// Configuration groups of the device alone: they mean nothing to one frame.
bool device_only(const std::string& path) {
  for (const char* g : {"stereo", "temporal", "calibration"}) {
    const std::string p(g);
    if (path == p || path.compare(0, p.size() + 1, p + ".") == 0) return true;
  }
  return false;
}

Params params_from(const py::object& params) {
  py::list items;
  if (params.is_none()) {
  } else if (py::isinstance<py::str>(params) || py::isinstance<py::dict>(params)) {
    items.append(params);
  } else if (py::isinstance<py::list>(params) || py::isinstance<py::tuple>(params)) {
    for (const auto& x : params) items.append(x);
  } else {
    throw py::type_error("params: a {PATH: value} dict, a 'PATH=VALUE' str or a list of them, not " +
                         py::str(py::type::of(params).attr("__name__")).cast<std::string>());
  }
  protocol::ConfigUpdate u = parse_assignments(py::args(py::tuple(items)));
  for (const auto& p : u.paths)
    if (device_only(p))
      fail(StatusCode::kInvalidArgument, "'" + p + "' is a setting of the device, not a rendering parameter");
  if (u.paths.empty()) return protocol::DeviceConfig{}.params;  // the defaults
  v1::SetConfigRequest req;
  protocol::to_proto(u, &req);
  protocol::DeviceConfig next;
  std::vector<std::string> changed;
  std::string field;
  check(protocol::apply_update(protocol::DeviceConfig{}, req, &next, &changed, &field));
  return next.params;
}

std::string dtype_name(const py::array& a) { return py::str(a.dtype()).cast<std::string>(); }

py::array as_array(const py::object& o, const char* what) {
  if (!py::isinstance<py::array>(o))
    throw py::type_error(std::string(what) + " must be a numpy array, not " +
                         py::str(py::type::of(o).attr("__name__")).cast<std::string>());
  return o.cast<py::array>();
}

// An (H, W, 3) uint8 array, C-contiguous (copied only if it is not).
py::array_t<std::uint8_t, py::array::c_style> rgb_arg(const py::object& o, const char* what) {
  py::array a = as_array(o, what);
  if (!a.dtype().is(py::dtype::of<std::uint8_t>()))
    throw py::type_error(std::string(what) + " must be uint8 RGB, not " + dtype_name(a));
  if (a.ndim() != 3 || a.shape(2) != 3 || a.shape(0) < 1 || a.shape(1) < 1)
    fail(StatusCode::kInvalidArgument, std::string(what) + " must have the shape (height, width, 3)");
  // The SDK's image limits (the views hold int sizes).
  if (a.shape(0) > io::kMaxImageSide || a.shape(1) > io::kMaxImageSide ||
      a.shape(0) * a.shape(1) > io::kMaxImagePixels)
    fail(StatusCode::kInvalidArgument, std::string(what) + " is " + std::to_string(a.shape(1)) + "x" +
                                           std::to_string(a.shape(0)) + ": at most " +
                                           std::to_string(io::kMaxImageSide) + " px a side and " +
                                           std::to_string(io::kMaxImagePixels) + " px in all");
  return py::array_t<std::uint8_t, py::array::c_style>::ensure(a);
}

ImageView<const std::uint8_t> view_of(const py::array_t<std::uint8_t, py::array::c_style>& a) {
  const int w = static_cast<int>(a.shape(1)), h = static_cast<int>(a.shape(0));
  return {a.data(), w, h, 3, static_cast<std::ptrdiff_t>(w) * 3};
}

ImageU8 copy_of(const py::array_t<std::uint8_t, py::array::c_style>& a) {
  ImageU8 img(static_cast<int>(a.shape(1)), static_cast<int>(a.shape(0)), 3);
  const auto v = view_of(a);
  for (int y = 0; y < v.height; ++y) std::memcpy(img.row(y), v.row(y), static_cast<std::size_t>(v.width) * 3);
  return img;
}

// Thread-safety: render() may be called from any thread; one frame at a time
// (the pipeline is thread-bound), the GIL released while it runs.
class Renderer {
 public:
  explicit Renderer(const std::string& backend) {
    Backend b;
    check(parse_backend(backend, &b));
    Status s;
    pipeline_ = make_pipeline(b, &s, &note_);
    if (!pipeline_) check(s.is_ok() ? Status(StatusCode::kInternal, "no pipeline for backend " + backend) : s);
  }
  std::string name() const { return pipeline_->name(); }
  const std::string& note() const { return note_; }

  py::object render(const py::object& image, const py::object& disparity, const py::object& params, bool refined) {
    auto rgb = rgb_arg(image, "image");
    py::array d = as_array(disparity, "disparity");
    if (!d.dtype().is(py::dtype::of<float>()))
      throw py::type_error("disparity must be float32 (px, < 0 missing), not " + dtype_name(d));
    const py::ssize_t h = rgb.shape(0), w = rgb.shape(1);
    if (d.ndim() != 2 || d.shape(0) != h || d.shape(1) != w)
      fail(StatusCode::kInvalidArgument, "disparity must have the image's shape (" + std::to_string(h) + ", " +
                                             std::to_string(w) + ")");
    auto disp = py::array_t<float, py::array::c_style>::ensure(d);
    const Params p = params_from(params);
    py::array_t<std::uint8_t> out({h, w, py::ssize_t(3)});
    py::array_t<float> refined_out;
    if (refined) refined_out = py::array_t<float>({h, w});
    FrameInput in;
    in.rgb = view_of(rgb);
    in.disparity = {disp.data(), static_cast<int>(w), static_cast<int>(h), 1, static_cast<std::ptrdiff_t>(w)};
    FrameOutput o;
    o.rgb = {out.mutable_data(), static_cast<int>(w), static_cast<int>(h), 3, static_cast<std::ptrdiff_t>(w) * 3};
    if (refined)
      o.refined_disparity = {refined_out.mutable_data(), static_cast<int>(w), static_cast<int>(h), 1,
                             static_cast<std::ptrdiff_t>(w)};
    Status s;
    {
      NoGil nogil;
      std::lock_guard<std::mutex> lock(mu_);
      s = pipeline_->configure(static_cast<int>(w), static_cast<int>(h));
      if (s.is_ok()) s = pipeline_->process(in, p, o, nullptr);
    }
    check(s);
    if (refined) return py::make_tuple(out, refined_out);
    return std::move(out);
  }

 private:
  std::mutex mu_;
  std::unique_ptr<DepthCuePipeline> pipeline_;
  std::string note_;
};

constexpr const char* kRenderDoc =
    "Renders the depth cues of one frame: `image` (H, W, 3) uint8 sRGB, `disparity` (H, W) float32 "
    "px of the left view (< 0 or non-finite: missing), `params` the depth-cue settings as the "
    "configuration's dotted paths ({'focus.distance_m': 3, 'dof.aperture_mm': 8}, 'usm.enabled=off', "
    "or a list of them; None: the defaults), validated as the device validates them. Returns the "
    "enhanced (H, W, 3) uint8 image, and with refined=True also the refined disparity (H, W) float32 "
    "(-1 missing). Bad types raise TypeError, bad shapes and values InvalidArgument naming the field. "
    "The GIL is released while it runs.";

const std::string& render_doc() {
  static const std::string doc = std::string(kRenderDoc) +
                                 " A Renderer made for one call (backend 'cpu', 'cuda' or 'auto'); keep a "
                                 "Renderer for a sequence.";
  return doc;
}

}  // namespace

void bind_render(py::module_& m) {
  m.attr("BUILT_WITH_CUDA") = built_with_cuda();
  py::class_<Renderer>(m, "Renderer",
                       "The depth-cue pipeline of one backend, kept for many frames (its buffers are reused "
                       "while the size stays). backend: 'cpu' (always), 'cuda' (Unavailable where this "
                       "build has no CUDA backend or the machine no usable GPU), 'auto' (CUDA where it "
                       "works, else the CPU: see note). Thread-safe (one frame at a time).")
      .def(py::init<const std::string&>(), py::arg("backend") = "cpu")
      .def_property_readonly("backend", &Renderer::name, "the backend's name ('cpu', 'cuda')")
      .def_property_readonly("note", &Renderer::note, "auto: why it fell back to the CPU ('' if it did not)")
      .def("render", &Renderer::render, py::arg("image"), py::arg("disparity"), py::arg("params") = py::none(),
           py::kw_only(), py::arg("refined") = false, kRenderDoc);
  m.def(
      "render",
      [](const py::object& image, const py::object& disparity, const py::object& params, const std::string& backend,
         bool refined) { return Renderer(backend).render(image, disparity, params, refined); },
      py::arg("image"), py::arg("disparity"), py::arg("params") = py::none(), py::kw_only(),
      py::arg("backend") = "cpu", py::arg("refined") = false,
      render_doc().c_str());
  m.def(
      "write_side_by_side",
      [](const py::object& before, const py::object& after, const py::object& path) {
        const std::string p = py::module_::import("os").attr("fspath")(path).cast<std::string>();
        ImageU8 a = copy_of(rgb_arg(before, "before")), b = copy_of(rgb_arg(after, "after"));
        Status s;
        {
          NoGil nogil;
          s = host::write_side_by_side(a, b, p);
        }
        check(s);
      },
      py::arg("before"), py::arg("after"), py::arg("path"),
      "Writes two (H, W, 3) uint8 images side by side (before | after) as .ppm, or .png where the SDK "
      "has OpenCV. All or nothing; errors name the file.");
}

}  // namespace depthcue::python
