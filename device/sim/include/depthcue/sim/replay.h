// depthcue: replay of rectified stereo pairs from disk (the `replay:DIR` source of
// depthcued), with their ground-truth disparity where the dataset has one.
//
// ReplaySource::open(DIR) walks DIR and everything below it, in name order, and
// takes as stereo pairs:
//   * Middlebury scene folders, by their file names:
//       2001  imL.png  + imR.png,   GT groundtruth.png, d = value / s, s = the first
//                                   line of info.txt (16 tsukuba, 8 venus; without
//                                   info.txt the GT is not used, see notes());
//       2003  im2.png  + im6.png,   GT disp2.png;
//       2005, 2006  view1.png + view5.png, GT disp1.png;
//             (2003-2006 store about the full-size disparity: d = value / s with
//              s = round(F / width), F = 1800 for 2003 and 1400 for 2005/2006: 4 at
//              quarter size, 3 at third size, 2 at half size, 1 at full size);
//       2014  im0.png  + im1.png,   GT disp0GT.pfm (float px, inf = none);
//       and <stem>L.<ext> + <stem>R.<ext> (OpenCV's aloeL.jpg / aloeR.jpg), GT
//       disp1.png as for 2005/2006. A GT stored at 1/k of the image size (k
//       integer, Aloe's half-size map) is upsampled (nearest) and multiplied by k;
//   * KITTI: a folder with image_2/ + image_3/ (2015; GT disp_occ_0/, else
//     disp_noc_0/) or colored_0/ + colored_1/ (2012; GT disp_occ/, else disp_noc/),
//     one pair per file name in the left folder, d = uint16 / 256, 0 = none;
//   * plain folders: <stem>_left.<ext> + <stem>_right.<ext>, or left/ + right/
//     subfolders with the same file names. Optional GT: <stem>_disp.pfm or
//     <stem>_disp.png beside the pair, or disparity/<stem>.{pfm,png} beside left/ and
//     right/; PFM is px (inf = none), a 16-bit PNG is px * 256 (KITTI's coding), an
//     8-bit PNG is px; 0 = none in PNG.
// <ext> is png, jpg, jpeg, ppm, pgm, bmp, tif or tiff (any case).
//
// Images are loaded with OpenCV as 8-bit RGB (grey is replicated, 16-bit reduced
// to 8 bits); ground truth as float px with -1 = none (the convention of
// StereoFrame::ground_truth). Pairs are ordered by name (their path relative to DIR)
// and read() loops over them: index i reads pair i mod size().
//
// Errors (every message names the folder or file): DIR missing -> kNotFound; DIR
// not a folder -> kInvalidArgument; no pair under DIR -> kNotFound, saying what was
// looked for; a left image without its right image -> kNotFound naming the missing
// file; an unreadable or undecodable image -> kIoError / kBadFormat; left and right
// (or GT) of different sizes -> kBadFormat with both sizes. On any read() error the
// frame's images are left empty (0 x 0), never half loaded.
//
// In a build without OpenCV, open() answers kUnavailable.
//
// Thread-safety: a ReplaySource is immutable after open(); read() is const and
// reentrant (each call decodes into the caller's frame).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "depthcue/sim/street_scene.h"
#include "depthcue/status.h"

namespace depthcue::sim {

/// One stereo pair found on disk.
struct ReplayPair {
  std::string name;          ///< path of the scene (or pair) relative to DIR, '/'-separated
  std::string layout;        ///< "middlebury2001", "middlebury2003", "middlebury2005/2006",
                             ///< "middlebury2014", "stem-L/R", "kitti2015", "kitti2012", "plain"
  std::string left_path;
  std::string right_path;
  std::string ground_truth_path;  ///< empty: no ground truth
  std::string ground_truth_coding;///< human-readable, e.g. "8-bit PNG, d = value / 4"
};

class ReplaySource {
 public:
  /// Scans `dir` (see the file comment). `fps` only sets StereoFrame::scene_time_s
  /// (index / fps), (0, 1000]. Null and *status set (naming the folder or file) when
  /// it finds no pair or cannot read the folder.
  static std::unique_ptr<ReplaySource> open(const std::string& dir, Status* status, double fps = 30.0);

  ~ReplaySource();
  ReplaySource(const ReplaySource&) = delete;
  ReplaySource& operator=(const ReplaySource&) = delete;

  const std::string& dir() const;
  std::size_t size() const;
  /// Pair `index` mod size() (negative indices wrap too).
  const ReplayPair& pair(std::int64_t index) const;
  const std::vector<ReplayPair>& pairs() const;
  /// What the scan noticed but did not treat as an error (e.g. a Middlebury 2001
  /// ground truth without info.txt, used without GT).
  const std::vector<std::string>& notes() const;

  /// Loads pair `index` mod size() into `out` (left, right: 8-bit RGB; ground_truth:
  /// px, -1 = none, or 0 x 0 when the pair has none; ground_truth_right: 0 x 0).
  /// out.index = index, out.scene_time_s = index / fps. Buffers are reused when
  /// large enough.
  Status read(std::int64_t index, StereoFrame& out) const;

  /// Reads every pair once; the first error, or ok. For a service that wants to
  /// refuse a bad folder at start rather than at its first bad pair.
  Status verify() const;

 private:
  struct Impl;
  explicit ReplaySource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace depthcue::sim
