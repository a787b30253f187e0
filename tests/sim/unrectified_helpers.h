// Helpers of the unrectified-camera tests: rectification of a raw frame, the
// rectified grid's relation to the ideal canvas, occlusion masks from a ground
// truth, photometric and matching error measures.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "depthcue/sim/unrectified_scene.h"
#include "depthcue/stereo/rectification_cv.h"
#include "same_bytes.h"

namespace depthcue::sim::test_unrectified {

inline ImageU8 remap(const ImageU8& in, const ImageF& mx, const ImageF& my) {
  stereo::StereoBuffer out;
  const Status s = stereo::remap_cv(stereo::StereoImage::from(in.cview()), mx, my, &out);
  if (!s) throw Error(s.code(), s.message());
  return std::move(out.u8);
}

struct RectifiedPair {
  ImageU8 left, right;
};
inline RectifiedPair rectify(const UnrectifiedFrame& f, const stereo::RectificationMaps& m) {
  return {remap(f.left, m.left_x, m.left_y), remap(f.right, m.right_x, m.right_y)};
}

/// The rectified grid in the ideal canvas: the rectified pair has the ideal
/// orientation, so rectified pixel (x, y) shows the ideal pixel of a scaling by
/// f_ideal / f_rect about the principal points.
struct Similarity {
  double s = 1, cxr = 0, cyr = 0, cxi = 0, cyi = 0;
  static Similarity of(const UnrectifiedStreetScene& scene, const stereo::RectificationMaps& m) {
    Similarity r;
    r.s = scene.ideal_focal_length_px() / m.focal_length_px;
    r.cxr = m.cx;
    r.cyr = m.cy;
    r.cxi = scene.ideal_scene().config().width * 0.5 - 0.5;
    r.cyi = scene.ideal_scene().config().height * 0.5 - 0.5;
    return r;
  }
  double x(double xr) const { return (xr - cxr) * s + cxi; }
  double y(double yr) const { return (yr - cyr) * s + cyi; }
  /// The ideal canvas image resampled (bilinear) to the rectified grid of the
  /// output size.
  ImageU8 resample(const ImageU8& ideal, int w, int h) const {
    ImageF mx(w, h, 1), my(w, h, 1);
    for (int yy = 0; yy < h; ++yy)
      for (int xx = 0; xx < w; ++xx) {
        mx.at(xx, yy) = static_cast<float>(x(xx));
        my.at(xx, yy) = static_cast<float>(y(yy));
      }
    return remap(ideal, mx, my);
  }
};

/// Mean |a - b| over every channel, `border` px kept off each side.
inline double mean_abs_diff(const ImageU8& a, const ImageU8& b, int border, int shift = 0) {
  double sum = 0;
  std::size_t n = 0;
  for (int y = border; y < a.height() - border; ++y)
    for (int x = border; x < a.width() - border - shift; ++x)
      for (int c = 0; c < a.channels(); ++c) {
        sum += std::abs(static_cast<int>(a.at(x, y, c)) - static_cast<int>(b.at(x + shift, y, c)));
        ++n;
      }
  return n ? sum / static_cast<double>(n) : 0.0;
}

inline ImageF to_grey(const ImageU8& im) {
  ImageF g(im.width(), im.height(), 1);
  for (int y = 0; y < im.height(); ++y)
    for (int x = 0; x < im.width(); ++x)
      g.at(x, y) = static_cast<float>(0.299 * im.at(x, y, 0) + 0.587 * im.at(x, y, 1) + 0.114 * im.at(x, y, 2));
  return g;
}

/// Non-occluded pixels of a left-view ground truth (1), from the ground truth
/// alone: a left pixel x with disparity d is seen by the right camera at r = x - d;
/// it is occluded when a pixel to its right lands at r' < r + 0.5 (a nearer
/// surface covers r; the half pixel absorbs the nearest-pixel resampling), or
/// when r lies outside the right image. Missing ground truth is 0.
inline ImageU8 nonoccluded(const ImageF& gt) {
  const int w = gt.width(), h = gt.height();
  ImageU8 m(w, h, 1);
  for (int y = 0; y < h; ++y) {
    double min_r = std::numeric_limits<double>::infinity();
    for (int x = w - 1; x >= 0; --x) {
      const float d = gt.at(x, y);
      if (d < 0) {
        m.at(x, y) = 0;
        continue;
      }
      const double r = x - d;
      m.at(x, y) = (r >= 0.0 && min_r >= r + 0.5) ? 1 : 0;
      min_r = std::min(min_r, r);
    }
  }
  return m;
}

/// Mean |left(x, y) - right(x - d - offset, y)| (bilinear, every channel) over the
/// mask's pixels whose right position lies inside the image.
inline double warp_error(const ImageU8& left, const ImageU8& right, const ImageF& gt, const ImageU8& mask,
                         float offset) {
  double sum = 0;
  std::size_t n = 0;
  for (int y = 0; y < left.height(); ++y)
    for (int x = 0; x < left.width(); ++x) {
      if (!mask.at(x, y)) continue;
      const double xr = x - gt.at(x, y) - offset;
      if (!(xr >= 0.0 && xr < right.width() - 1.0)) continue;
      const int x0 = static_cast<int>(xr);
      const double a = xr - x0;
      for (int c = 0; c < 3; ++c) {
        const double v = (1 - a) * right.at(x0, y, c) + a * right.at(x0 + 1, y, c);
        sum += std::fabs(left.at(x, y, c) - v);
        ++n;
      }
    }
  return n ? sum / static_cast<double>(n) : 0.0;
}

/// Bad-pixel rate: among the mask's pixels with a ground truth, those whose
/// estimate is missing (< 0) or off by more than `threshold`. *density: the
/// fraction of them with an estimate.
inline double bad_rate(const ImageF& est, const ImageF& gt, const ImageU8& mask, float threshold, double* density) {
  std::size_t n = 0, bad = 0, have = 0;
  for (int y = 0; y < gt.height(); ++y)
    for (int x = 0; x < gt.width(); ++x) {
      if (!mask.at(x, y) || gt.at(x, y) < 0) continue;
      ++n;
      const float d = est.at(x, y);
      have += d >= 0;
      bad += d < 0 || std::fabs(d - gt.at(x, y)) > threshold;
    }
  if (density) *density = n ? static_cast<double>(have) / n : 0.0;
  return n ? static_cast<double>(bad) / n : 1.0;
}

/// The true correspondences of the raw pair, on the raw left grid: each raw left
/// pixel's ray meets the ideal canvas, where the ideal ground truth (nearest)
/// gives the ideal right position, whose raw right position (through the right
/// lens) is the match. d = u_left - u_right (what a matcher that takes the raw
/// pair for rectified should find), dy = v_right - v_left (what it cannot).
struct RawTruth {
  ImageF d;               ///< -1 = none (sky included: its d is the rotation's offset)
  ImageU8 nonocc;         ///< 1 where valid and not occluded in the ideal pair
  std::vector<double> dy; ///< vertical offsets of the non-occluded pixels
};
inline RawTruth raw_truth(const UnrectifiedStreetScene& scene, const UnrectifiedFrame& f) {
  const int w = f.left.width(), h = f.left.height();
  const ImageF& igt = f.ideal.ground_truth;
  const ImageU8 inonocc = nonoccluded(igt);
  RawTruth t;
  t.d.resize(w, h, 1);
  t.nonocc.resize(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      t.d.at(x, y) = -1.0f;
      t.nonocc.at(x, y) = 0;
      const double ix = scene.map_x(0).at(x, y), iy = scene.map_y(0).at(x, y);
      const int nx = static_cast<int>(std::floor(ix + 0.5)), ny = static_cast<int>(std::floor(iy + 0.5));
      if (nx < 0 || ny < 0 || nx >= igt.width() || ny >= igt.height()) continue;
      const float di = igt.at(nx, ny);
      if (di < 0) continue;
      double u = 0, v = 0;
      if (!scene.ideal_to_raw(1, ix - di, iy, &u, &v)) continue;
      if (!(u >= 0 && u <= w - 1.0 && v >= 0 && v <= h - 1.0)) continue;
      t.d.at(x, y) = static_cast<float>(x - u);
      if (inonocc.at(nx, ny) && x - u >= 0) {
        t.nonocc.at(x, y) = 1;
        if ((x % 4) == 0 && (y % 4) == 0) t.dy.push_back(v - y);
      }
    }
  return t;
}

/// Vertical offsets of textured left patches (11x11) found in the right view by
/// a 2-D SSD search (x within 2 px of x - d, y within +-range; parabola in y), on
/// a 12 px grid of the mask's pixels.
inline std::vector<double> vertical_offsets(const ImageF& l, const ImageF& r, const ImageF& d, const ImageU8& mask,
                                            int range) {
  const int w = l.width(), h = l.height(), k = 5;
  std::vector<double> out;
  auto ssd = [&](int x, int y, int xr, int yr) {
    double s = 0;
    for (int j = -k; j <= k; ++j)
      for (int i = -k; i <= k; ++i) {
        const double e = l.at(x + i, y + j) - r.at(xr + i, yr + j);
        s += e * e;
      }
    return s;
  };
  const int m = k + range + 4;
  for (int y = m; y < h - m; y += 12)
    for (int x = m; x < w - m; x += 12) {
      if (!mask.at(x, y) || d.at(x, y) < 0) continue;
      double mean = 0, sq = 0;
      for (int j = -k; j <= k; ++j)
        for (int i = -k; i <= k; ++i) {
          mean += l.at(x + i, y + j);
          sq += l.at(x + i, y + j) * l.at(x + i, y + j);
        }
      const double nk = (2 * k + 1) * (2 * k + 1);
      mean /= nk;
      if (sq / nk - mean * mean < 25.0) continue;  // std dev < 5 levels: too flat to locate
      const int xc = static_cast<int>(std::lround(x - d.at(x, y)));
      if (xc - 2 - k < 0 || xc + 2 + k >= w) continue;
      double best = std::numeric_limits<double>::infinity();
      int bx = 0, by = 0;
      for (int yy = -range; yy <= range; ++yy)
        for (int xx = xc - 2; xx <= xc + 2; ++xx) {
          const double s = ssd(x, y, xx, y + yy);
          if (s < best) {
            best = s;
            bx = xx;
            by = yy;
          }
        }
      if (by == -range || by == range) continue;  // no minimum inside the window
      const double sm = ssd(x, y, bx, y + by - 1), sp = ssd(x, y, bx, y + by + 1);
      const double den = sm + sp - 2 * best;
      out.push_back(by + (den > 0 ? (sm - sp) / (2 * den) : 0.0));
    }
  return out;
}

/// The q-quantile (0..1) of |v|.
inline double percentile_abs(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  for (double& x : v) x = std::fabs(x);
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * (v.size() - 1))];
}

}  // namespace depthcue::sim::test_unrectified
