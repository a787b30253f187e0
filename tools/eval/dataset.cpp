// Scene discovery and loading for depthcue-eval. See dataset.h.
#include "dataset.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "depthcue/io/pfm.h"
#include "depthcue/io/pnm.h"
#include "depthcue/pixel_formulas.h"

#if defined(DEPTHCUE_EVAL_WITH_OPENCV)
#include "depthcue/io/cv/image_file.h"
#endif

namespace depthcue::eval {
namespace fs = std::filesystem;
namespace {

bool exists(const std::string& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

// The file for a stem: the first existing of the given extensions.
std::string with_ext(const std::string& stem, std::initializer_list<const char*> exts) {
  for (const char* e : exts)
    if (exists(stem + e)) return stem + e;
  return "";
}

bool has_image(const std::string& stem) { return !with_ext(stem, {".png", ".jpg", ".ppm", ".pgm", ".pfm"}).empty(); }

std::string first_line_number(const std::string& path, int line) {
  std::ifstream f(path);
  std::string s;
  for (int i = 0; i <= line && std::getline(f, s); ++i)
    if (i == line) return s;
  return "";
}

Status read_rgb(const std::string& stem, ImageU8* out) {
#if defined(DEPTHCUE_EVAL_WITH_OPENCV)
  if (const std::string p = with_ext(stem, {".png", ".jpg"}); !p.empty()) return io::read_rgb8(p, out);
#endif
  if (const std::string p = with_ext(stem, {".ppm"}); !p.empty()) {
    io::PnmImage im;
    if (Status s = io::read_pnm(p, &im); !s) return s;
    if (im.channels() != 3 || im.is_16bit())
      return {StatusCode::kBadFormat, p + ": expected an 8-bit RGB PPM"};
    out->resize(im.pixels.width(), im.pixels.height(), 3);
    for (int y = 0; y < out->height(); ++y)
      for (int x = 0; x < out->width() * 3; ++x) out->row(y)[x] = static_cast<std::uint8_t>(im.pixels.row(y)[x]);
    return Status::ok();
  }
  if (!with_ext(stem, {".png", ".jpg"}).empty())
    return {StatusCode::kUnavailable,
            stem + ".png/.jpg: this build reads PNG/JPEG only with OpenCV; convert the data with depthcue-stereo-convert"};
  return {StatusCode::kNotFound, stem + ".{png,jpg,ppm}: no such image"};
}

// Grey samples as stored (palette expanded), 8 or 16 bit.
Status read_grey(const std::string& stem, Image<std::uint16_t>* out) {
#if defined(DEPTHCUE_EVAL_WITH_OPENCV)
  if (const std::string p = with_ext(stem, {".png"}); !p.empty()) {
    io::GreyImage g;
    if (Status s = io::read_grey(p, &g); !s) return s;
    *out = std::move(g.samples);
    return Status::ok();
  }
#endif
  if (const std::string p = with_ext(stem, {".pgm"}); !p.empty()) {
    io::PnmImage im;
    if (Status s = io::read_pnm(p, &im); !s) return s;
    if (im.channels() != 1) return {StatusCode::kBadFormat, p + ": expected a grey PGM"};
    *out = std::move(im.pixels);
    return Status::ok();
  }
  if (!with_ext(stem, {".png"}).empty())
    return {StatusCode::kUnavailable,
            stem + ".png: this build reads PNG only with OpenCV; convert the data with depthcue-stereo-convert"};
  return {StatusCode::kNotFound, stem + ".{png,pgm}: no such image"};
}

Status read_gt(const std::string& stem, bool pfm, double scale, ImageF* out) {
  if (pfm) {
    const std::string p = stem + ".pfm";
    ImageF raw;
    if (Status s = io::read_pfm(p, &raw); !s) return s;
    if (raw.channels() != 1) return {StatusCode::kBadFormat, p + ": expected a 1-channel PFM"};
    out->resize(raw.width(), raw.height(), 1);
    for (int y = 0; y < raw.height(); ++y)
      for (int x = 0; x < raw.width(); ++x) {
        const float v = raw.at(x, y);
        out->at(x, y) = std::isfinite(v) && v >= 0 ? static_cast<float>(v / scale) : px::kMissing;
      }
    return Status::ok();
  }
  Image<std::uint16_t> g;
  if (Status s = read_grey(stem, &g); !s) return s;
  out->resize(g.width(), g.height(), 1);
  for (int y = 0; y < g.height(); ++y)
    for (int x = 0; x < g.width(); ++x) {
      const int v = g.at(x, y);
      out->at(x, y) = v == 0 ? px::kMissing : static_cast<float>(v / scale);
    }
  return Status::ok();
}

Status read_mask(const std::string& stem, bool mask2014, Image<std::uint8_t>* out) {
  Image<std::uint16_t> g;
  if (Status s = read_grey(stem, &g); !s) return s;
  out->resize(g.width(), g.height(), 1);
  for (int y = 0; y < g.height(); ++y)
    for (int x = 0; x < g.width(); ++x) out->at(x, y) = mask2014 ? g.at(x, y) == 255 : g.at(x, y) == 255;
  return Status::ok();
}

void downsample2(const ImageU8& in, ImageU8* out) {
  const int w = in.width() / 2, h = in.height() / 2, c = in.channels();
  out->resize(w, h, c);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int k = 0; k < c; ++k) {
        const int s = in.at(2 * x, 2 * y, k) + in.at(2 * x + 1, 2 * y, k) + in.at(2 * x, 2 * y + 1, k) +
                      in.at(2 * x + 1, 2 * y + 1, k);
        out->at(x, y, k) = static_cast<std::uint8_t>((s + 2) / 4);
      }
}

void add_middlebury(const fs::path& root, const std::string& ds, std::vector<SceneInfo>* out) {
  std::error_code ec;
  const fs::path dir = root / ds;
  if (!fs::is_directory(dir, ec)) return;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_directory()) continue;
    const std::string d = e.path().string() + "/";
    SceneInfo s;
    s.dataset = ds;
    s.dir = d;
    s.name = ds + "/" + e.path().filename().string();
    if (ds == "middlebury2001") {
      s.left = d + "imL";
      s.right = d + "imR";
      s.gt = d + "groundtruth";
      const std::string sc = first_line_number(d + "info.txt", 0);
      s.gt_scale = sc.empty() ? 8 : std::atof(sc.c_str());
      if (!(s.gt_scale > 0)) s.gt_scale = 8;
      // Line 2: the number of disparity labels of the scene (15 for tsukuba, 19 for
      // venus): the search range, rounded up to 16.
      const int labels = std::atoi(first_line_number(d + "info.txt", 1).c_str());
      s.num_disparities = labels > 0 ? std::clamp((labels + 15) / 16 * 16, 16, 512) : 32;
    } else if (ds == "middlebury2003") {
      s.left = d + "im2";
      s.right = d + "im6";
      s.gt = d + "disp2";
      s.gt_right = d + "disp6";
      s.gt_scale = 4;
      s.num_disparities = 64;
    } else if (ds == "middlebury2005" || ds == "middlebury2006") {
      s.left = d + "view1";
      s.right = d + "view5";
      s.gt = d + "disp1";
      s.gt_right = d + "disp5";
      s.gt_scale = ds == "middlebury2005" ? 3 : 2;
      s.num_disparities = ds == "middlebury2005" ? 96 : 128;
    } else {  // 2014
      s.left = d + "im0";
      s.right = d + "im1";
      s.gt = d + "disp0GT";
      s.gt_pfm = true;
      s.gt_scale = 1;
      s.mask_2014 = true;
      s.nonocc = d + "mask0nocc";
      s.num_disparities = 128;
      std::ifstream f(d + "calib.txt");
      std::string line;
      while (std::getline(f, line))
        if (line.rfind("ndisp=", 0) == 0) {
          const int n = std::atoi(line.c_str() + 6);
          if (n > 0) s.num_disparities = std::clamp((n + 15) / 16 * 16, 16, 512);
        }
    }
    if (ds == "middlebury2001" || ds == "middlebury2003") {
      if (has_image(d + "nonocc")) s.nonocc = d + "nonocc";
      if (has_image(d + "all")) s.all = d + "all";
    }
    if (has_image(s.left) && has_image(s.right) && (has_image(s.gt) || exists(s.gt + ".pfm"))) out->push_back(s);
  }
}

void add_kitti(const fs::path& root, const std::string& ds, const char* l, const char* r, const char* gt,
               std::vector<SceneInfo>* out) {
  std::error_code ec;
  const fs::path dir = root / ds / "training";
  if (!fs::is_directory(dir / gt, ec)) return;
  for (const auto& e : fs::directory_iterator(dir / gt, ec)) {
    const std::string stem = e.path().stem().string();  // NNNNNN_10
    if (stem.size() < 4 || stem.substr(stem.size() - 3) != "_10") continue;
    SceneInfo s;
    s.dataset = ds;
    s.dir = dir.string() + "/";
    s.name = ds + "/" + stem.substr(0, stem.size() - 3);
    s.left = (dir / l / stem).string();
    s.right = (dir / r / stem).string();
    s.gt = (dir / gt / stem).string();
    s.gt_scale = 256;
    s.num_disparities = 128;
    if (has_image(s.left) && has_image(s.right)) out->push_back(s);
  }
}

}  // namespace

bool can_read_png() {
#if defined(DEPTHCUE_EVAL_WITH_OPENCV)
  return true;
#else
  return false;
#endif
}

Status find_scenes(const std::string& root, std::vector<SceneInfo>* scenes) {
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return {StatusCode::kNotFound, root + ": no such folder"};
  scenes->clear();
  for (const char* ds : {"middlebury2001", "middlebury2003", "middlebury2005", "middlebury2006", "middlebury2014"})
    add_middlebury(root, ds, scenes);
  add_kitti(root, "kitti2012", "colored_0", "colored_1", "disp_occ", scenes);
  add_kitti(root, "kitti2015", "image_2", "image_3", "disp_occ_0", scenes);
  const fs::path aloe = fs::path(root) / "opencv_aloe";
  if (has_image((aloe / "aloeL").string()) && has_image((aloe / "aloeR").string()) &&
      has_image((aloe / "disp1").string())) {
    SceneInfo s;
    s.dataset = "opencv_aloe";
    s.name = "opencv_aloe";
    s.dir = aloe.string() + "/";
    s.left = (aloe / "aloeL").string();
    s.right = (aloe / "aloeR").string();
    s.gt = (aloe / "disp1").string();
    s.gt_scale = 2;
    s.downsample2 = true;
    s.num_disparities = 128;
    scenes->push_back(s);
  }
  std::sort(scenes->begin(), scenes->end(), [](const SceneInfo& a, const SceneInfo& b) { return a.name < b.name; });
  if (scenes->empty()) return {StatusCode::kNotFound, root + ": no stereo scenes found (see docs/STEREO.md)"};
  return Status::ok();
}

Status select_scenes(const std::string& filter, std::vector<SceneInfo>* scenes) {
  if (filter.empty()) return Status::ok();
  std::vector<std::string> want;
  std::stringstream ss(filter);
  for (std::string t; std::getline(ss, t, ',');)
    if (!t.empty()) want.push_back(t);
  std::vector<SceneInfo> keep;
  for (const std::string& w : want) {
    bool found = false;
    for (const SceneInfo& s : *scenes) {
      const std::string last = s.name.substr(s.name.rfind('/') + 1);
      if (s.name == w || last == w || s.dataset == w) {
        if (std::none_of(keep.begin(), keep.end(), [&](const SceneInfo& k) { return k.name == s.name; }))
          keep.push_back(s);
        found = true;
      }
    }
    if (!found) return {StatusCode::kNotFound, "--scenes: no scene called \"" + w + "\""};
  }
  std::sort(keep.begin(), keep.end(), [](const SceneInfo& a, const SceneInfo& b) { return a.name < b.name; });
  *scenes = keep;
  return Status::ok();
}

Status load_scene(const SceneInfo& info, Scene* scene) {
  scene->info = info;
  ImageU8 l, r;
  if (Status s = read_rgb(info.left, &l); !s) return s;
  if (Status s = read_rgb(info.right, &r); !s) return s;
  if (info.downsample2) {
    downsample2(l, &scene->left);
    downsample2(r, &scene->right);
  } else {
    scene->left = std::move(l);
    scene->right = std::move(r);
  }
  const int w = scene->left.width(), h = scene->left.height();
  if (scene->right.width() != w || scene->right.height() != h)
    return {StatusCode::kBadFormat, info.name + ": the left and right images differ in size"};
  if (Status s = read_gt(info.gt, info.gt_pfm, info.gt_scale, &scene->gt); !s) return s;
  if (scene->gt.width() != w || scene->gt.height() != h)
    return {StatusCode::kBadFormat, info.gt + ": the ground truth is " + std::to_string(scene->gt.width()) + "x" +
                                        std::to_string(scene->gt.height()) + ", the images " + std::to_string(w) +
                                        "x" + std::to_string(h)};
  // "all": the dataset's mask, else every pixel with GT.
  if (!info.all.empty()) {
    if (Status s = read_mask(info.all, false, &scene->all); !s) return s;
  } else {
    scene->all.resize(w, h, 1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) scene->all.at(x, y) = scene->gt.at(x, y) >= 0;
  }
  scene->nonocc = Image<std::uint8_t>();
  scene->nonocc_derived = false;
  if (!info.nonocc.empty()) {
    if (Status s = read_mask(info.nonocc, info.mask_2014, &scene->nonocc); !s) return s;
  } else if (!info.gt_right.empty() && (info.dataset == "middlebury2005" || info.dataset == "middlebury2006")) {
    // Derived: GT pixels whose match in the right GT agrees within 1 px.
    ImageF gr;
    if (Status s = read_gt(info.gt_right, false, info.gt_scale, &gr); !s) return s;
    scene->nonocc.resize(w, h, 1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const float d = scene->gt.at(x, y);
        bool ok = d >= 0;
        if (ok) {
          const int xr = static_cast<int>(std::lround(x - d));
          ok = xr >= 0 && xr < w && gr.at(xr, y) >= 0 && std::fabs(gr.at(xr, y) - d) <= 1.0f;
        }
        scene->nonocc.at(x, y) = ok;
      }
    scene->nonocc_derived = true;
  }
  for (const auto* m : {&scene->all, &scene->nonocc})
    if (!m->empty() && (m->width() != w || m->height() != h))
      return {StatusCode::kBadFormat, info.name + ": a mask differs in size from the images"};
  // Masks never count pixels without GT.
  for (auto* m : {&scene->all, &scene->nonocc})
    if (!m->empty())
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          if (scene->gt.at(x, y) < 0) m->at(x, y) = 0;
  return Status::ok();
}

}  // namespace depthcue::eval
