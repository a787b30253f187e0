// Stereo calibration in OpenCV FileStorage files.
#include "depthcue/stereo/calibration_cv.h"

#include <opencv2/core.hpp>

#include <cmath>

#include "depthcue/io/file.h"

namespace depthcue::stereo {
namespace {

Status bad(const std::string& name, const std::string& what) { return {StatusCode::kBadFormat, name + ": " + what}; }

struct Sources {
  cv::FileStorage a, b;
  std::string an, bn;
  // The node for `key` and the name of its file; empty node if absent.
  Status find(const char* key, cv::FileNode* node, std::string* file) const {
    cv::FileNode na = a.isOpened() ? a[key] : cv::FileNode();
    cv::FileNode nb = b.isOpened() ? b[key] : cv::FileNode();
    if (!na.empty() && !nb.empty()) return bad(an, std::string("key ") + key + " is also in " + bn);
    *node = !na.empty() ? na : nb;
    *file = !na.empty() ? an : bn;
    return Status::ok();
  }
};

Status read_mat(const Sources& s, const char* key, const char* alt, int rows, int cols, bool vector_any,
                std::vector<double>* out, bool required) {
  cv::FileNode n;
  std::string file;
  if (Status st = s.find(key, &n, &file); !st) return st;
  if (n.empty() && alt) {
    if (Status st = s.find(alt, &n, &file); !st) return st;
  }
  if (n.empty()) {
    if (!required) {
      out->clear();
      return Status::ok();
    }
    return bad(s.an, std::string("missing key ") + key);
  }
  cv::Mat m;
  try {
    n >> m;
  } catch (const cv::Exception& e) {
    return bad(file, std::string(key) + " is not a matrix (" + e.what() + ")");
  }
  if (m.empty()) return bad(file, std::string(key) + " is not a matrix");
  cv::Mat d;
  m.convertTo(d, CV_64F);
  if (vector_any) {
    if (d.rows != 1 && d.cols != 1) return bad(file, std::string(key) + " must be a vector");
  } else if (d.rows != rows || d.cols != cols) {
    return bad(file, std::string(key) + " must be " + std::to_string(rows) + "x" + std::to_string(cols) + ", not " +
                         std::to_string(d.rows) + "x" + std::to_string(d.cols));
  }
  d = d.reshape(1, 1);
  out->assign(d.ptr<double>(0), d.ptr<double>(0) + d.cols);
  for (double v : *out)
    if (!std::isfinite(v)) return bad(file, std::string(key) + " holds a non-finite value");
  return Status::ok();
}

Status open(const std::string& path, cv::FileStorage* fs) {
  std::vector<std::uint8_t> probe;
  if (Status s = io::read_file(path, &probe, std::size_t{64} << 20); !s) return s;  // kNotFound / kIoError
  try {
    if (!fs->open(path, cv::FileStorage::READ)) return bad(path, "not an OpenCV FileStorage file (YAML/XML)");
  } catch (const cv::Exception& e) {
    return bad(path, std::string("cannot be parsed as YAML/XML: ") + e.what());
  }
  return Status::ok();
}

}  // namespace

Status read_opencv_calibration(const std::string& path, StereoCalibration* out, const std::string& extrinsics_path) {
  Sources s;
  s.an = path;
  s.bn = extrinsics_path;
  if (Status st = open(path, &s.a); !st) return st;
  if (!extrinsics_path.empty()) {
    if (Status st = open(extrinsics_path, &s.b); !st) return st;
  }
  std::vector<double> m1, d1, m2, d2, r, t;
  if (Status st = read_mat(s, "M1", "K1", 3, 3, false, &m1, true); !st) return st;
  if (Status st = read_mat(s, "M2", "K2", 3, 3, false, &m2, true); !st) return st;
  if (Status st = read_mat(s, "D1", nullptr, 0, 0, true, &d1, false); !st) return st;
  if (Status st = read_mat(s, "D2", nullptr, 0, 0, true, &d2, false); !st) return st;
  if (Status st = read_mat(s, "R", nullptr, 3, 3, false, &r, true); !st) return st;
  if (Status st = read_mat(s, "T", nullptr, 0, 0, true, &t, true); !st) return st;
  if (t.size() != 3) return bad(path, "T must hold 3 values");
  StereoCalibration c;
  c.source = extrinsics_path.empty() ? path : path + " + " + extrinsics_path;
  c.left = {m1[0], m1[4], m1[2], m1[5], d1};
  c.right = {m2[0], m2[4], m2[2], m2[5], d2};
  for (int i = 0; i < 9; ++i) c.rotation[i] = r[i];
  double unit = 1.0;
  {
    cv::FileNode n;
    std::string file;
    if (Status st = s.find("translation_unit", &n, &file); !st) return st;
    if (!n.empty()) {
      if (!n.isString()) return bad(file, "translation_unit must be a string (m, cm, mm)");
      const std::string u = n.string();
      if (u == "m") unit = 1.0;
      else if (u == "cm") unit = 0.01;
      else if (u == "mm") unit = 0.001;
      else return bad(file, "translation_unit = \"" + u + "\" is not m, cm or mm");
    }
  }
  for (int i = 0; i < 3; ++i) c.translation_m[i] = t[i] * unit;
  {
    cv::FileNode w, h, sz;
    std::string fw, fh, fs;
    if (Status st = s.find("image_width", &w, &fw); !st) return st;
    if (Status st = s.find("image_height", &h, &fh); !st) return st;
    if (Status st = s.find("image_size", &sz, &fs); !st) return st;
    if (!w.empty() && !h.empty()) {
      if (!w.isInt() || !h.isInt()) return bad(fw, "image_width and image_height must be integers");
      c.width = static_cast<int>(w);
      c.height = static_cast<int>(h);
    } else if (!sz.empty()) {
      std::vector<int> v;
      try {
        sz >> v;
      } catch (const cv::Exception&) {
        v.clear();
      }
      if (v.size() != 2) return bad(fs, "image_size must be [width, height]");
      c.width = v[0];
      c.height = v[1];
    } else {
      return bad(path, "missing image size (image_width and image_height, or image_size)");
    }
  }
  if (Status st = validate(c); !st) return {StatusCode::kBadFormat, st.message()};
  *out = c;
  return Status::ok();
}

Status write_opencv_calibration(const std::string& path, const StereoCalibration& c) {
  if (Status st = validate(c); !st) return st;
  const std::string ext = io::lower_extension(path);
  if (ext != ".yml" && ext != ".yaml" && ext != ".xml")
    return {StatusCode::kInvalidArgument, path + ": the extension must be .yml, .yaml or .xml"};
  std::string text;
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    auto k = [](const CameraIntrinsics& i) { return cv::Mat((cv::Mat_<double>(3, 3) << i.fx, 0, i.cx, 0, i.fy, i.cy, 0, 0, 1)); };
    fs << "image_width" << c.width << "image_height" << c.height;
    fs << "M1" << k(c.left);
    if (!c.left.distortion.empty()) fs << "D1" << cv::Mat(c.left.distortion, true).reshape(1, 1);
    fs << "M2" << k(c.right);
    if (!c.right.distortion.empty()) fs << "D2" << cv::Mat(c.right.distortion, true).reshape(1, 1);
    fs << "R" << cv::Mat(3, 3, CV_64F, const_cast<double*>(c.rotation.data())).clone();
    fs << "T" << cv::Mat(3, 1, CV_64F, const_cast<double*>(c.translation_m.data())).clone();
    fs << "translation_unit" << "m";
    text = fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    return {StatusCode::kInternal, path + ": OpenCV failed to encode the calibration: " + e.what()};
  }
  return io::write_file_atomically(path, text.data(), text.size());
}

}  // namespace depthcue::stereo
