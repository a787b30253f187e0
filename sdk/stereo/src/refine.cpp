// Disparity refinement modes. See depthcue/stereo/refine.h.
#include "depthcue/stereo/refine.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "depthcue/cpu_reference.h"
#include "depthcue/fill_median.h"
#include "depthcue/pixel_formulas.h"

namespace depthcue::stereo {
namespace {

bool valid(float d) { return px::is_valid_disparity(d); }

// Lab of an 8-bit RGB or grey image.
void to_lab(ImageView<const std::uint8_t> img, cpu::LabPlanes* lab) {
  if (img.channels == 3) {
    cpu::srgb8_to_lab(img, *lab);
    return;
  }
  ImageU8 rgb(img.width, img.height, 3);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int c = 0; c < 3; ++c) rgb.at(x, y, c) = img.at(x, y);
  cpu::srgb8_to_lab(rgb.cview(), *lab);
}

void fill_weighted_median(const cpu::LabPlanes& lab, ImageView<const float> raw, const ImageF& filled,
                          const RefineParams& p, ImageF* out) {
  const int w = raw.width, h = raw.height, r = p.wm_radius;
  out->resize(w, h, 1);
  const float inv_c = 1.0f / (2.0f * p.wm_sigma_color * p.wm_sigma_color);
  const float inv_s = 1.0f / (2.0f * p.wm_sigma_space * p.wm_sigma_space);
  // Spatial weights once.
  std::vector<float> ws(static_cast<std::size_t>(2 * r + 1) * (2 * r + 1));
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx)
      ws[static_cast<std::size_t>(dy + r) * (2 * r + 1) + (dx + r)] =
          std::exp(-static_cast<float>(dx * dx + dy * dy) * inv_s);
#pragma omp parallel
  {
    std::vector<std::pair<float, float>> vw;  // (value, weight)
    vw.reserve(ws.size());
#pragma omp for schedule(dynamic, 8)
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const float d0 = raw.at(x, y);
        if (valid(d0) || !valid(filled.at(x, y))) {
          out->at(x, y) = valid(d0) ? d0 : filled.at(x, y);
          continue;
        }
        const float L = lab.L.at(x, y), A = lab.a.at(x, y), B = lab.b.at(x, y);
        vw.clear();
        float total = 0;
        for (int dy = -r; dy <= r; ++dy) {
          const int yy = y + dy;
          if (yy < 0 || yy >= h) continue;
          for (int dx = -r; dx <= r; ++dx) {
            const int xx = x + dx;
            if (xx < 0 || xx >= w) continue;
            const float v = filled.at(xx, yy);
            if (!valid(v)) continue;
            const float dl = lab.L.at(xx, yy) - L, da = lab.a.at(xx, yy) - A, db = lab.b.at(xx, yy) - B;
            const float wt = ws[static_cast<std::size_t>(dy + r) * (2 * r + 1) + (dx + r)] *
                             std::exp(-(dl * dl + da * da + db * db) * inv_c);
            vw.emplace_back(v, wt);
            total += wt;
          }
        }
        std::sort(vw.begin(), vw.end());
        float acc = 0;
        float med = vw.empty() ? filled.at(x, y) : vw.back().first;
        for (const auto& [v, wt] : vw) {
          acc += wt;
          if (acc >= 0.5f * total) {
            med = v;
            break;
          }
        }
        out->at(x, y) = med;
      }
    }
  }
}

// Mode fill_median_all after the fill median: `passes` passes of px::fill_median_at
// over every pixel of *map (in place, through `scratch`).
void median_all_passes(ImageView<const std::uint8_t> rgb, const FillMedianTables& t, int passes, ImageF* map,
                       ImageF* scratch) {
  const int w = map->width(), h = map->height();
  scratch->resize(w, h, 1);
  for (int pass = 0; pass < passes; ++pass) {
    const ImageF& src = *map;
#pragma omp parallel
    {
      float vals[kFillMedianMaxTaps];
      std::int32_t wts[kFillMedianMaxTaps];
#pragma omp for schedule(static)
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          scratch->at(x, y) = px::fill_median_at(src.row(0), static_cast<int>(src.stride()), rgb.data,
                                                 static_cast<int>(rgb.stride), w, h, x, y, t.space, t.colour,
                                                 t.radius, vals, wts);
    }
    std::swap(*map, *scratch);
  }
}

}  // namespace

const char* to_string(RefineMode m) {
  switch (m) {
    case RefineMode::kPaper: return "paper";
    case RefineMode::kFillMedian: return "fill_median";
    case RefineMode::kBackground: return "background";
    case RefineMode::kFillWeightedMedian: return "fill_wm";
    case RefineMode::kFillMedianAll: return "fill_median_all";
  }
  return "unknown";
}

Status parse_refine_mode(std::string_view text, RefineMode* out) {
  for (RefineMode m : {RefineMode::kFillMedian, RefineMode::kPaper, RefineMode::kBackground,
                       RefineMode::kFillWeightedMedian, RefineMode::kFillMedianAll})
    if (text == to_string(m)) {
      *out = m;
      return Status::ok();
    }
  return {StatusCode::kInvalidArgument,
          "refine mode \"" + std::string(text) +
              "\" is not one of fill_median, paper, background, fill_wm, fill_median_all"};
}

Status validate(const RefineParams& p) {
  if (p.mode != RefineMode::kPaper && p.mode != RefineMode::kBackground && p.mode != RefineMode::kFillWeightedMedian &&
      p.mode != RefineMode::kFillMedian && p.mode != RefineMode::kFillMedianAll)
    return {StatusCode::kInvalidArgument, "mode = " + std::to_string(static_cast<int>(p.mode)) + " is not a refine mode"};
  if (p.wm_radius < 1 || p.wm_radius > 32)
    return {StatusCode::kInvalidArgument, "wm_radius = " + std::to_string(p.wm_radius) + " is out of range [1, 32]"};
  if (!(p.wm_sigma_color > 0 && p.wm_sigma_color <= 100))
    return {StatusCode::kInvalidArgument,
            "wm_sigma_color = " + std::to_string(p.wm_sigma_color) + " is out of range (0, 100]"};
  if (!(p.wm_sigma_space > 0 && p.wm_sigma_space <= 100))
    return {StatusCode::kInvalidArgument,
            "wm_sigma_space = " + std::to_string(p.wm_sigma_space) + " is out of range (0, 100]"};
  if (p.all_passes < 1 || p.all_passes > 8)
    return {StatusCode::kInvalidArgument, "all_passes = " + std::to_string(p.all_passes) + " is out of range [1, 8]"};
  if (!(p.min_confidence >= 0 && p.min_confidence < 1))
    return {StatusCode::kInvalidArgument,
            "min_confidence = " + std::to_string(p.min_confidence) + " is out of range [0, 1)"};
  if (p.mode == RefineMode::kPaper || p.mode == RefineMode::kFillMedian || p.mode == RefineMode::kFillMedianAll) {
    if (Status s = depthcue::validate(p.pipeline); !s) return {s.code(), "pipeline." + s.message()};
  }
  return Status::ok();
}

void background_fill(ImageView<const float> raw, ImageF* filled) { cpu::background_fill(raw, filled); }

Status refine_disparity(ImageView<const std::uint8_t> rgb, ImageView<const float> raw, const RefineParams& p,
                        ImageF* refined) {
  return refine_disparity(rgb, raw, ImageView<const float>{}, p, refined);
}

Status refine_disparity(ImageView<const std::uint8_t> rgb, ImageView<const float> raw,
                        ImageView<const float> confidence, const RefineParams& p, ImageF* refined) {
  if (Status s = validate(p); !s) return s;
  if (rgb.empty() || raw.empty() || rgb.width != raw.width || rgb.height != raw.height ||
      (rgb.channels != 1 && rgb.channels != 3) || raw.channels != 1)
    return {StatusCode::kInvalidArgument,
            "refine: the image (" + std::to_string(rgb.width) + "x" + std::to_string(rgb.height) + "x" +
                std::to_string(rgb.channels) + ") and the disparity (" + std::to_string(raw.width) + "x" +
                std::to_string(raw.height) + "x" + std::to_string(raw.channels) +
                ") must be non-empty, of one size, RGB or grey and one-channel"};
  if (!confidence.empty() && (confidence.width != raw.width || confidence.height != raw.height ||
                              confidence.channels != 1))
    return {StatusCode::kInvalidArgument,
            "refine: the confidence (" + std::to_string(confidence.width) + "x" + std::to_string(confidence.height) +
                "x" + std::to_string(confidence.channels) + ") must be one-channel and of the disparity's size"};
  if (p.mode == RefineMode::kFillMedianAll && p.min_confidence > 0 && confidence.empty())
    return {StatusCode::kInvalidArgument,
            "refine: min_confidence = " + std::to_string(p.min_confidence) + " needs the matcher's confidence map"};
  switch (p.mode) {
    case RefineMode::kBackground:
      background_fill(raw, refined);
      return Status::ok();
    case RefineMode::kPaper: {
      cpu::LabPlanes lab;
      to_lab(rgb, &lab);
      ImageF d;
      cpu::sanitize_disparity(raw, d);
      cpu::Decomposition dec;
      cpu::decompose(lab, d, p.pipeline, dec);
      *refined = ImageF::copy_of(dec.D_c.cview());
      return Status::ok();
    }
    case RefineMode::kFillMedian:
    case RefineMode::kFillMedianAll: {
      if (rgb.channels != 3) {
        ImageU8 colour(rgb.width, rgb.height, 3);
        for (int y = 0; y < rgb.height; ++y)
          for (int x = 0; x < rgb.width; ++x)
            for (int c = 0; c < 3; ++c) colour.at(x, y, c) = rgb.at(x, y);
        return refine_disparity(colour.cview(), raw, confidence, p, refined);
      }
      FillMedianTables tables;
      const FillMedianParams& f = p.pipeline.fill_median;
      make_fill_median_tables(f.radius, f.sigma_color, f.sigma_space, &tables);
      ImageF d, filled;
      cpu::sanitize_disparity(raw, d);
      if (p.mode == RefineMode::kFillMedianAll && p.min_confidence > 0)
        for (int y = 0; y < d.height(); ++y)
          for (int x = 0; x < d.width(); ++x)
            if (!(confidence.at(x, y) >= p.min_confidence)) d.at(x, y) = px::kMissing;
      cpu::fill_median(rgb, d.cview(), tables, &filled, refined);
      if (p.mode == RefineMode::kFillMedianAll) median_all_passes(rgb, tables, p.all_passes, refined, &filled);
      return Status::ok();
    }
    case RefineMode::kFillWeightedMedian: {
      cpu::LabPlanes lab;
      to_lab(rgb, &lab);
      ImageF filled;
      background_fill(raw, &filled);
      fill_weighted_median(lab, raw, filled, p, refined);
      return Status::ok();
    }
  }
  return {StatusCode::kInvalidArgument, "refine: unknown mode"};
}

}  // namespace depthcue::stereo
