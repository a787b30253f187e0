// depthcue-stereo-convert: copies a stereo data folder (shared/data/stereo layout)
// with every PNG/JPEG image rewritten as PPM (views) or PGM (ground truth and
// masks, 8 or 16 bit, values as stored, palettes expanded), PFM and text files
// copied as they are, so that depthcue-eval reads it in a build without OpenCV
// (the GPU machine).
//
//   depthcue-stereo-convert --data DIR --out DIR [--scenes a,b]
//
// Exit codes: 0 success, 1 a file failed, 2 a usage error.
#include <cstdio>
#include <filesystem>
#include <string>

#include "dataset.h"
#include "depthcue/io/cv/image_file.h"
#include "depthcue/io/pnm.h"

namespace fs = std::filesystem;
using depthcue::Status;
using depthcue::StatusCode;

namespace {

std::string src_of(const std::string& stem) {
  for (const char* e : {".png", ".jpg", ".pfm"})
    if (fs::exists(stem + e)) return stem + e;
  return "";
}

Status convert(const std::string& stem, bool rgb, const fs::path& root, const fs::path& out) {
  const std::string src = src_of(stem);
  if (src.empty()) return {StatusCode::kNotFound, stem + ": no .png/.jpg/.pfm"};
  const fs::path rel = fs::relative(fs::path(stem), root);
  const fs::path dst_stem = out / rel;
  std::error_code ec;
  fs::create_directories(dst_stem.parent_path(), ec);
  if (ec) return {StatusCode::kIoError, dst_stem.parent_path().string() + ": " + ec.message()};
  if (src.size() > 4 && src.substr(src.size() - 4) == ".pfm") {
    fs::copy_file(src, dst_stem.string() + ".pfm", fs::copy_options::overwrite_existing, ec);
    return ec ? Status(StatusCode::kIoError, src + ": " + ec.message()) : Status::ok();
  }
  if (rgb) {
    depthcue::ImageU8 im;
    if (Status s = depthcue::io::read_rgb8(src, &im); !s) return s;
    return depthcue::io::write_pnm(dst_stem.string() + ".ppm", im.cview());
  }
  depthcue::io::GreyImage g;
  if (Status s = depthcue::io::read_grey(src, &g); !s) return s;
  if (g.bits == 8) {
    depthcue::ImageU8 im(g.samples.width(), g.samples.height(), 1);
    for (int y = 0; y < im.height(); ++y)
      for (int x = 0; x < im.width(); ++x) im.at(x, y) = static_cast<std::uint8_t>(g.samples.at(x, y));
    return depthcue::io::write_pnm(dst_stem.string() + ".pgm", im.cview());
  }
  return depthcue::io::write_pnm(dst_stem.string() + ".pgm", g.samples.cview(), 65535);
}

}  // namespace

int main(int argc, char** argv) {
  std::string data, out, scenes;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--data" || a == "--out" || a == "--scenes") && i + 1 < argc) {
      (a == "--data" ? data : (a == "--out" ? out : scenes)) = argv[++i];
    } else if (a == "--help" || a == "-h") {
      std::printf("usage: depthcue-stereo-convert --data DIR --out DIR [--scenes a,b]\n");
      return 0;
    } else {
      std::fprintf(stderr, "depthcue-stereo-convert: unknown or incomplete option %s\n", a.c_str());
      return 2;
    }
  }
  if (data.empty() || out.empty()) {
    std::fprintf(stderr, "usage: depthcue-stereo-convert --data DIR --out DIR [--scenes a,b]\n");
    return 2;
  }
  std::vector<depthcue::eval::SceneInfo> list;
  if (Status s = depthcue::eval::find_scenes(data, &list); !s) {
    std::fprintf(stderr, "depthcue-stereo-convert: %s\n", s.message().c_str());
    return 2;
  }
  if (Status s = depthcue::eval::select_scenes(scenes, &list); !s) {
    std::fprintf(stderr, "depthcue-stereo-convert: %s\n", s.message().c_str());
    return 2;
  }
  const fs::path root = fs::canonical(data);
  int failures = 0;
  for (const auto& sc : list) {
    const std::pair<std::string, bool> files[] = {{sc.left, true},     {sc.right, true}, {sc.gt, false},
                                                  {sc.gt_right, false}, {sc.nonocc, false}, {sc.all, false}};
    for (const auto& [stem, rgb] : files) {
      if (stem.empty()) continue;
      const std::string canon = (fs::canonical(fs::path(stem).parent_path()) / fs::path(stem).filename()).string();
      if (Status s = convert(canon, rgb, root, out); !s) {
        std::fprintf(stderr, "depthcue-stereo-convert: %s\n", s.to_string().c_str());
        ++failures;
      }
    }
    for (const char* t : {"info.txt", "dmin.txt", "calib.txt"}) {
      const fs::path f = fs::path(sc.dir) / t;
      if (!fs::exists(f)) continue;
      std::error_code ec;
      const fs::path dst = fs::path(out) / fs::relative(fs::canonical(f), root);
      fs::create_directories(dst.parent_path(), ec);
      fs::copy_file(f, dst, fs::copy_options::overwrite_existing, ec);
      if (ec) {
        std::fprintf(stderr, "depthcue-stereo-convert: %s: %s\n", f.string().c_str(), ec.message().c_str());
        ++failures;
      }
    }
    std::fprintf(stderr, "converted %s\n", sc.name.c_str());
  }
  return failures ? 1 : 0;
}
