// depthcue-eval: the stereo datasets of shared/data/stereo, found and loaded.
//
// Layouts read (each dataset's own file names, GT format and masks):
//   middlebury2001/<scene>/  imL, imR, groundtruth (/ info.txt line 1), nonocc, all
//   middlebury2003/<scene>/  im2, im6, disp2 (/4), nonocc, all
//   middlebury2005/<scene>/  view1, view5, disp1 (/3), disp5 -> derived nonocc
//   middlebury2006/<scene>/  view1, view5, disp1 (/2), disp5 -> derived nonocc
//   middlebury2014/<scene>/  im0, im1, disp0GT.pfm (inf = none), mask0nocc (255/128/0), calib.txt (ndisp)
//   kitti2012/training/      colored_0|1/NNNNNN_10, disp_occ (16-bit, /256) -> scene kitti2012/NNNNNN
//   kitti2015/training/      image_2|3/NNNNNN_10, disp_occ_0 (16-bit, /256) -> scene kitti2015/NNNNNN
//   opencv_aloe/             aloeL.jpg, aloeR.jpg (full size, box-downsampled by 2 to the
//                            half-size GT), disp1 (/2)
// Every image is looked up by its stem: <stem>.png or .jpg through OpenCV where the
// build has it, else <stem>.ppm / .pgm (written by depthcue-stereo-convert, for the
// GPU machine, which has no OpenCV). PFM is read without OpenCV. Palette PNGs are
// expanded through their palette.
//
// The disparity search range of each dataset (min 0): 2001: info.txt's label count
// (line 2) rounded up to 16 (tsukuba 16, venus 32), 2003: 64,
// 2005: 96, 2006: 128, 2014: calib.txt's ndisp rounded up to 16, KITTI: 128,
// Aloe (half size): 128.
//
// Thread-safety: reentrant.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::eval {

/// One scene on disk.
struct SceneInfo {
  std::string name;     ///< e.g. "middlebury2003/cones", "kitti2015/000001"
  std::string dataset;  ///< "middlebury2001", ..., "kitti2015", "opencv_aloe"
  std::string dir;      ///< the folder holding the files
  std::string left, right, gt, gt_right;  ///< paths without extension (gt_right may be empty)
  std::string nonocc, all;                ///< mask paths without extension, or empty
  bool gt_pfm = false;                    ///< GT is PFM (inf = none), else 8/16-bit (0 = none)
  double gt_scale = 1;                    ///< d = stored / scale
  bool mask_2014 = false;                 ///< nonocc from mask0nocc (255 = non-occluded)
  bool downsample2 = false;               ///< box-downsample the images by 2 (Aloe)
  int num_disparities = 128;
};

/// A scene in memory.
struct Scene {
  SceneInfo info;
  ImageU8 left, right;   ///< 8-bit RGB
  ImageF gt;             ///< left view, px; -1 = no ground truth
  Image<std::uint8_t> nonocc, all;  ///< 1 = evaluated; empty image = no such mask
  bool nonocc_derived = false;      ///< nonocc from a left-right check of the two GT maps
};

/// Finds every scene under `root`, sorted by name. Errors: kNotFound if none.
Status find_scenes(const std::string& root, std::vector<SceneInfo>* scenes);
/// Keeps the scenes whose name or last path component is in the comma-separated
/// `filter` (empty = all). kNotFound naming a filter entry that matches nothing.
Status select_scenes(const std::string& filter, std::vector<SceneInfo>* scenes);
/// Loads images, GT and masks. Errors name the file.
Status load_scene(const SceneInfo& info, Scene* scene);

/// True if this build reads PNG/JPEG (OpenCV).
bool can_read_png();

}  // namespace depthcue::eval
