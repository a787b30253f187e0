// depthcue sim: replay of stereo pairs from disk (see depthcue/sim/replay.h).
#include "depthcue/sim/replay.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#ifdef DEPTHCUE_SIM_WITH_REPLAY
#include <filesystem>
#include <fstream>
#include <set>

#include "depthcue/io/cv/disparity_png.h"
#include "depthcue/io/cv/image_file.h"
#include "depthcue/io/disparity_file.h"
#endif

namespace depthcue::sim {

namespace {

/// How a pair's ground truth is decoded.
struct GtRule {
  enum Kind { kNone, kFixed, kFullWidth, kPlain } kind = kNone;
  double scale = 1.0;       // kFixed: d = stored / scale
  double full_width = 0.0;  // kFullWidth: d = stored / round(full_width / stored width)
};

struct Entry {
  ReplayPair pub;
  GtRule gt;
};

std::string size_str(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

}  // namespace

struct ReplaySource::Impl {
  std::string dir;
  double fps = 30.0;
  std::vector<Entry> entries;
  std::vector<ReplayPair> pairs;
  std::vector<std::string> notes;
#ifdef DEPTHCUE_SIM_WITH_REPLAY
  io::DisparityFiles files = io::cv_disparity_files();
#endif

  const Entry& entry(std::int64_t index) const {
    const auto n = static_cast<std::int64_t>(entries.size());
    return entries[static_cast<std::size_t>(((index % n) + n) % n)];
  }
  Status load(const Entry& e, StereoFrame& out) const;
};

ReplaySource::ReplaySource(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ReplaySource::~ReplaySource() = default;
const std::string& ReplaySource::dir() const { return impl_->dir; }
std::size_t ReplaySource::size() const { return impl_->entries.size(); }
const ReplayPair& ReplaySource::pair(std::int64_t index) const { return impl_->entry(index).pub; }
const std::vector<ReplayPair>& ReplaySource::pairs() const { return impl_->pairs; }
const std::vector<std::string>& ReplaySource::notes() const { return impl_->notes; }

Status ReplaySource::read(std::int64_t index, StereoFrame& out) const {
  const Entry& e = impl_->entry(index);
  Status st = impl_->load(e, out);
  out.ground_truth_right.resize(0, 0, 1);
  if (!st.is_ok()) {
    out.left.resize(0, 0, 3);
    out.right.resize(0, 0, 3);
    out.ground_truth.resize(0, 0, 1);
    return st;
  }
  out.index = index;
  out.scene_time_s = static_cast<double>(index) / impl_->fps;
  return st;
}

Status ReplaySource::verify() const {
  StereoFrame f;
  for (std::size_t k = 0; k < impl_->entries.size(); ++k)
    if (Status st = read(static_cast<std::int64_t>(k), f); !st.is_ok()) return st;
  return Status::ok();
}

#ifndef DEPTHCUE_SIM_WITH_REPLAY

std::unique_ptr<ReplaySource> ReplaySource::open(const std::string& dir, Status* status, double fps) {
  (void)fps;
  *status = {StatusCode::kUnavailable, "replay:" + dir + ": this build has no image decoder (built without OpenCV)"};
  return nullptr;
}

Status ReplaySource::Impl::load(const Entry&, StereoFrame&) const {
  return {StatusCode::kUnavailable, "replay: built without OpenCV"};
}

#else

namespace {

namespace fs = std::filesystem;

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  return s;
}

bool is_image(const std::string& name) {
  const std::string ext = lower(fs::path(name).extension().string());
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".ppm" || ext == ".pgm" || ext == ".bmp" ||
         ext == ".tif" || ext == ".tiff";
}

/// Regular files of `d` (names), sorted.
std::vector<std::string> files_of(const fs::path& d) {
  std::vector<std::string> out;
  for (const fs::directory_entry& e : fs::directory_iterator(d))
    if (e.is_regular_file()) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

bool is_dir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}
bool is_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

class Scanner {
 public:
  Scanner(fs::path root, std::vector<Entry>& entries, std::vector<std::string>& notes)
      : root_(std::move(root)), entries_(entries), notes_(notes) {}

  Status run() {
    std::vector<fs::path> dirs{root_};
    for (fs::recursive_directory_iterator it(root_, fs::directory_options::skip_permission_denied), end; it != end;
         ++it)
      if (it->is_directory()) dirs.push_back(it->path());
    std::sort(dirs.begin(), dirs.end());
    for (const fs::path& d : dirs) {
      if (consumed(d)) continue;
      if (Status st = scan_dir(d); !st.is_ok()) return st;
    }
    return Status::ok();
  }

 private:
  bool consumed(const fs::path& d) const {
    for (const fs::path& c : consumed_) {
      const std::string a = d.generic_string(), b = c.generic_string();
      if (a == b || (a.size() > b.size() && a.compare(0, b.size(), b) == 0 && a[b.size()] == '/')) return true;
    }
    return false;
  }

  /// The pair's name: its path relative to DIR; DIR's own name for DIR itself (a
  /// scene folder given directly).
  std::string name_of(const fs::path& p) const {
    const std::string r = p.lexically_relative(root_).generic_string();
    if (!r.empty() && r != ".") return r;
    const fs::path base = root_.lexically_normal().filename().empty() ? root_.lexically_normal().parent_path().filename()
                                                                      : root_.lexically_normal().filename();
    return base.empty() ? std::string(".") : base.string();
  }

  void add(const std::string& name, const char* layout, const fs::path& l, const fs::path& r, const fs::path& gt,
           GtRule rule, std::string coding) {
    Entry e;
    e.pub.name = name;
    e.pub.layout = layout;
    e.pub.left_path = l.string();
    e.pub.right_path = r.string();
    if (!gt.empty() && rule.kind != GtRule::kNone) {
      e.pub.ground_truth_path = gt.string();
      e.pub.ground_truth_coding = std::move(coding);
      e.gt = rule;
    }
    entries_.push_back(std::move(e));
  }

  static Status missing_right(const fs::path& left, const fs::path& right) {
    return {StatusCode::kNotFound,
            "replay: " + left.string() + " has no right image (expected " + right.string() + ")"};
  }

  Status scan_kitti(const fs::path& d, const char* ldir, const char* rdir, const char* gt0, const char* gt1,
                    const char* layout) {
    for (const char* sub : {ldir, rdir, gt0, gt1}) consumed_.push_back(d / sub);
    const fs::path gdir = is_dir(d / gt0) ? d / gt0 : d / gt1;
    for (const std::string& f : files_of(d / ldir)) {
      if (!is_image(f)) continue;
      const fs::path l = d / ldir / f, r = d / rdir / f, g = gdir / f;
      if (!is_file(r)) return missing_right(l, r);
      GtRule rule;
      rule.kind = GtRule::kFixed;
      rule.scale = 256.0;
      add(name_of(d / fs::path(f).stem()), layout, l, r, is_file(g) ? g : fs::path(), rule,
          "16-bit PNG, d = value / 256, 0 = none");
    }
    return Status::ok();
  }

  Status scan_lr_folders(const fs::path& d) {
    for (const char* sub : {"left", "right", "disparity"}) consumed_.push_back(d / sub);
    for (const std::string& f : files_of(d / "left")) {
      if (!is_image(f)) continue;
      const fs::path l = d / "left" / f, r = d / "right" / f;
      if (!is_file(r)) return missing_right(l, r);
      const std::string stem = fs::path(f).stem().string();
      fs::path g;
      for (const char* ext : {".pfm", ".png"})
        if (g.empty() && is_file(d / "disparity" / (stem + ext))) g = d / "disparity" / (stem + ext);
      GtRule rule;
      rule.kind = GtRule::kPlain;
      add(name_of(d / stem), "plain", l, r, g, rule, "PFM px, or PNG: 16-bit px * 256, 8-bit px; 0 = none");
    }
    return Status::ok();
  }

  Status scan_dir(const fs::path& d) {
    if (is_dir(d / "image_2") && is_dir(d / "image_3"))
      if (Status st = scan_kitti(d, "image_2", "image_3", "disp_occ_0", "disp_noc_0", "kitti2015"); !st) return st;
    if (is_dir(d / "colored_0") && is_dir(d / "colored_1"))
      if (Status st = scan_kitti(d, "colored_0", "colored_1", "disp_occ", "disp_noc", "kitti2012"); !st) return st;
    if (is_dir(d / "left") && is_dir(d / "right"))
      if (Status st = scan_lr_folders(d); !st) return st;

    const std::vector<std::string> files = files_of(d);
    const std::set<std::string> have(files.begin(), files.end());
    std::set<std::string> used;
    auto has = [&](const std::string& f) { return have.count(f) != 0; };

    // Middlebury scene folders.
    struct Scene {
      const char* left;
      const char* right;
      const char* gt;
      const char* layout;
      GtRule::Kind kind;
      double value;  // scale (kFixed) or full width (kFullWidth)
      const char* coding;
    };
    static const Scene kScenes[] = {
        {"imL.png", "imR.png", "groundtruth.png", "middlebury2001", GtRule::kFixed, 0.0,
         "8-bit PNG, d = value / (info.txt line 1), 0 = none"},
        {"im2.png", "im6.png", "disp2.png", "middlebury2003", GtRule::kFullWidth, 1800.0,
         "8-bit PNG, d = value / round(1800 / width), 0 = none"},
        {"view1.png", "view5.png", "disp1.png", "middlebury2005/2006", GtRule::kFullWidth, 1400.0,
         "8-bit PNG, d = value / round(1400 / width), 0 = none"},
        {"im0.png", "im1.png", "disp0GT.pfm", "middlebury2014", GtRule::kFixed, 1.0, "PFM, px, inf = none"},
    };
    for (const Scene& s : kScenes) {
      if (!has(s.left)) continue;
      if (!has(s.right)) return missing_right(d / s.left, d / s.right);
      used.insert(s.left);
      used.insert(s.right);
      GtRule rule;
      rule.kind = s.kind;
      if (s.kind == GtRule::kFullWidth) rule.full_width = s.value;
      else rule.scale = s.value;
      fs::path gt = has(s.gt) ? d / s.gt : fs::path();
      if (!gt.empty() && rule.kind == GtRule::kFixed && rule.scale == 0.0) {
        // Middlebury 2001 (LocalExpStereo's copy): the scale is line 1 of info.txt.
        double scale = 0.0;
        std::ifstream info(d / "info.txt");
        if (info) info >> scale;
        if (info && std::isfinite(scale) && scale > 0.0) {
          rule.scale = scale;
        } else {
          notes_.push_back("replay: " + (d / s.gt).string() +
                                ": ground truth not used (its scale comes from the first line of info.txt, "
                                "which is missing or not a positive number)");
          gt.clear();
        }
      }
      add(name_of(d), s.layout, d / s.left, d / s.right, gt, rule, s.coding);
    }
    // <stem>L.<ext> + <stem>R.<ext> (OpenCV's sample pair, aloeL.jpg / aloeR.jpg).
    for (const std::string& f : files) {
      if (used.count(f) || !is_image(f)) continue;
      const fs::path p(f);
      const std::string stem = p.stem().string(), ext = p.extension().string();
      if (stem.size() < 2 || stem.back() != 'L') continue;
      const std::string rf = stem.substr(0, stem.size() - 1) + "R" + ext;
      if (!has(rf) || used.count(rf)) continue;
      used.insert(f);
      used.insert(rf);
      GtRule rule;
      rule.kind = GtRule::kFullWidth;
      rule.full_width = 1400.0;
      add(name_of(d / stem.substr(0, stem.size() - 1)), "stem-L/R", d / f, d / rf,
          has("disp1.png") ? d / "disp1.png" : fs::path(), rule,
          "8-bit PNG, d = value / round(1400 / width), 0 = none");
    }
    // <stem>_left.<ext> + <stem>_right.<ext>.
    for (const std::string& f : files) {
      if (used.count(f) || !is_image(f)) continue;
      const fs::path p(f);
      const std::string stem = p.stem().string();
      const std::string tag = "_left";
      if (stem.size() <= tag.size() || stem.compare(stem.size() - tag.size(), tag.size(), tag) != 0) continue;
      const std::string base = stem.substr(0, stem.size() - tag.size());
      std::string rf = base + "_right" + p.extension().string();
      if (!has(rf)) {
        for (const std::string& g : files)
          if (fs::path(g).stem().string() == base + "_right" && is_image(g)) rf = g;
      }
      if (!has(rf)) return missing_right(d / f, d / (base + "_right" + p.extension().string()));
      used.insert(f);
      used.insert(rf);
      fs::path gt;
      for (const char* ext : {".pfm", ".png"})
        if (gt.empty() && has(base + "_disp" + ext)) gt = d / (base + "_disp" + ext);
      GtRule rule;
      rule.kind = GtRule::kPlain;
      add(name_of(d / base), "plain", d / f, d / rf, gt, rule, "PFM px, or PNG: 16-bit px * 256, 8-bit px; 0 = none");
    }
    return Status::ok();
  }

  fs::path root_;
  std::vector<Entry>& entries_;
  std::vector<std::string>& notes_;
  std::vector<fs::path> consumed_;
};

/// Nearest-neighbour upsampling by an integer factor k, disparities times k.
void upsample_disparity(const ImageF& in, int k, int w, int h, ImageF& out) {
  out.resize(w, h, 1);
  for (int y = 0; y < h; ++y) {
    const float* src = in.row(std::min(y / k, in.height() - 1));
    float* dst = out.row(y);
    for (int x = 0; x < w; ++x) {
      const float d = src[std::min(x / k, in.width() - 1)];
      dst[x] = d < 0.0f ? -1.0f : d * static_cast<float>(k);
    }
  }
}

}  // namespace

std::unique_ptr<ReplaySource> ReplaySource::open(const std::string& dir, Status* status, double fps) {
  std::unique_ptr<ReplaySource> out;
  *status = [&]() -> Status {
    if (!(fps > 0.0 && fps <= 1000.0))
      return {StatusCode::kInvalidArgument, "fps = " + std::to_string(fps) + " is out of range (0, 1000]"};
    std::error_code ec;
    const fs::path root(dir);
    if (dir.empty() || !fs::exists(root, ec))
      return {StatusCode::kNotFound, "replay: folder '" + dir + "' does not exist"};
    if (!fs::is_directory(root, ec)) return {StatusCode::kInvalidArgument, "replay: '" + dir + "' is not a folder"};
    auto impl = std::make_unique<Impl>();
    impl->dir = dir;
    impl->fps = fps;
    try {
      Scanner scanner(root, impl->entries, impl->notes);
      if (Status st = scanner.run(); !st.is_ok()) return st;
    } catch (const fs::filesystem_error& e) {
      return {StatusCode::kIoError, std::string("replay: cannot list '") + dir + "': " + e.what()};
    }
    if (impl->entries.empty())
      return {StatusCode::kNotFound,
              "replay: no stereo pairs under '" + dir +
                  "' (looked for Middlebury scene folders: imL/imR, im2/im6, view1/view5, im0/im1, <stem>L/<stem>R; "
                  "KITTI image_2/ + image_3/ or colored_0/ + colored_1/; <stem>_left/<stem>_right files; "
                  "left/ + right/ folders)"};
    std::stable_sort(impl->entries.begin(), impl->entries.end(),
                     [](const Entry& a, const Entry& b) { return a.pub.name < b.pub.name; });
    for (const Entry& e : impl->entries) impl->pairs.push_back(e.pub);
    out.reset(new ReplaySource(std::move(impl)));
    return Status::ok();
  }();
  return out;
}

Status ReplaySource::Impl::load(const Entry& e, StereoFrame& out) const {
  const ReplayPair& p = e.pub;
  if (Status st = io::read_rgb8(p.left_path, &out.left); !st.is_ok()) return st;
  if (Status st = io::read_rgb8(p.right_path, &out.right); !st.is_ok()) return st;
  const int w = out.left.width(), h = out.left.height();
  if (out.right.width() != w || out.right.height() != h)
    return {StatusCode::kBadFormat, "replay: " + p.name + ": the left image " + p.left_path + " is " +
                                        size_str(w, h) + " but the right image " + p.right_path + " is " +
                                        size_str(out.right.width(), out.right.height())};
  if (p.ground_truth_path.empty()) {
    out.ground_truth.resize(0, 0, 1);
    return Status::ok();
  }
  ImageF& gt = out.ground_truth;  // decoded in place; replaced only for a smaller map
  const std::string& g = p.ground_truth_path;
  const bool pfm = lower(fs::path(g).extension().string()) == ".pfm";
  if (e.gt.kind == GtRule::kPlain && !pfm) {
    io::GreyImage grey;
    if (Status st = io::read_grey(g, &grey); !st.is_ok()) return st;
    const float inv = grey.bits == 16 ? 1.0f / 256.0f : 1.0f;
    gt.resize(grey.samples.width(), grey.samples.height(), 1);
    for (int y = 0; y < gt.height(); ++y)
      for (int x = 0; x < gt.width(); ++x) {
        const std::uint16_t v = grey.samples.at(x, y);
        gt.at(x, y) = v == 0 ? -1.0f : static_cast<float>(v) * inv;
      }
  } else {
    io::DisparityCoding coding;
    coding.scale = e.gt.kind == GtRule::kFixed ? e.gt.scale : 1.0;
    if (Status st = files.load(g, coding, &gt); !st.is_ok()) return st;
    if (e.gt.kind == GtRule::kFullWidth) {
      const double s = std::max(1.0, std::round(e.gt.full_width / gt.width()));
      const float inv = static_cast<float>(1.0 / s);
      for (int y = 0; y < gt.height(); ++y)
        for (int x = 0; x < gt.width(); ++x)
          if (gt.at(x, y) >= 0.0f) gt.at(x, y) *= inv;
    }
  }
  if (gt.width() == w && gt.height() == h) return Status::ok();
  // A ground truth at 1/k of the image size (Middlebury's half-size Aloe map).
  const int k = gt.width() > 0 ? w / gt.width() : 0;
  if (k >= 2 && w - k * gt.width() < k && h / gt.height() == k && h - k * gt.height() < k) {
    const ImageF small = std::move(gt);
    upsample_disparity(small, k, w, h, out.ground_truth);
    return Status::ok();
  }
  return {StatusCode::kBadFormat, "replay: " + p.name + ": the ground truth " + g + " is " +
                                      size_str(gt.width(), gt.height()) + " but the images are " + size_str(w, h)};
}

#endif  // DEPTHCUE_SIM_WITH_REPLAY

}  // namespace depthcue::sim
