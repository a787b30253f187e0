// depthcue: a calibration chessboard held in front of the unrectified synthetic
// rig (target depthcue_sim_unrectified; needs OpenCV).
//
// The board is a plane in the ideal left camera's frame (x right, y down, z
// forward, metres); each raw pixel of either view is traced through the raw
// camera model (UnrectifiedStreetScene::raw_to_ideal: undistortion, the
// camera's rotation against its ideal twin) to the board, so the corners land
// where the rig's true intrinsics and extrinsics put them: what a stereo
// calibration must recover is UnrectifiedStreetScene::calibration(). Pixels
// are anti-aliased (4 x 4 samples, the board's coordinates interpolated across
// the pixel from its corners' exact rays); where no board is, the street stays.
//
// Thread-safety: the functions are reentrant.
#pragma once

#include <cstdint>
#include <vector>

#include "depthcue/sim/unrectified_scene.h"
#include "depthcue/status.h"

namespace depthcue::sim {

/// A chessboard: inner_cols x inner_rows inner corners (OpenCV's pattern size),
/// so (inner_cols + 1) x (inner_rows + 1) squares, and a white border.
struct ChessboardConfig {
  int inner_cols = 9;          ///< [3, 30]
  int inner_rows = 6;          ///< [3, 30]; differs from inner_cols (an asymmetric board has one orientation)
  double square_m = 0.04;      ///< (0, 1] m
  double border_squares = 1.0; ///< white border, in squares, [0.5, 4]
};
/// Checks the ranges above; names the bad field ("board.inner_cols", ...).
Status validate(const ChessboardConfig& c);

/// Where the board is: its centre (metres) and its rotation vector (radians,
/// Rodrigues: board axes -> ideal left camera axes), in the ideal left camera's
/// frame. The board's own x runs along its inner_cols, y along its inner_rows.
struct BoardPose {
  double rx = 0, ry = 0, rz = 0;
  double tx = 0, ty = 0, tz = 1.0;
};

/// Draws the board at `pose` into frame->left and frame->right (the raw views of
/// `scene`'s size, as render() made them); `blur_px` > 0 then blurs the board's
/// part of each view with a Gaussian of that sigma (a board moved during the
/// exposure, or out of focus). Returns false (drawing nothing) if the board,
/// border included, is not wholly inside both views.
bool draw_calibration_board(const UnrectifiedStreetScene& scene, const ChessboardConfig& board,
                            const BoardPose& pose, double blur_px, UnrectifiedFrame* frame);

/// The board's inner corners as the raw views show them (OpenCV pixel
/// coordinates, row by row from the board's first corner): the exact positions a
/// corner detector should find. False if a corner is behind a camera.
bool project_board_corners(const UnrectifiedStreetScene& scene, const ChessboardConfig& board,
                           const BoardPose& pose, int view, std::vector<double>* xy);

/// `count` poses that a technician would show the rig: spread over the picture
/// (a grid of positions, near and far), tilted up to about 35 degrees about both
/// axes and rolled a little, each wholly inside both views. Deterministic.
std::vector<BoardPose> calibration_poses(const UnrectifiedStreetScene& scene, const ChessboardConfig& board,
                                         int count);

/// The sequence the synthetic source shows with a board (capture::SourceOptions::
/// calibration_board): each pose of calibration_poses(count) held still for
/// `hold_frames`, then moved to the next over `move_frames` frames, blurred by
/// its motion (sigma up to `move_blur_px`), looping.
struct BoardSequence {
  int poses = 16;           ///< [2, 256]
  int hold_frames = 10;     ///< [1, 10000]
  int move_frames = 4;      ///< [0, 10000]
  double move_blur_px = 3.0;///< [0, 20]
};
Status validate(const BoardSequence& s);
/// The pose and blur of frame `index` of the sequence (`poses` from
/// calibration_poses(seq.poses)); *still: a held frame.
void board_in_frame(const BoardSequence& seq, const std::vector<BoardPose>& poses, std::int64_t index,
                    BoardPose* pose, double* blur_px, bool* still);

}  // namespace depthcue::sim
