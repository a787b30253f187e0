// depthcue-eval, depthcue-sgm-rejections: fields of our SGM's parameters set from the
// command line, as `key=value` pairs (e.g. "p2=200,adaptive_p2_scale=8").
//
// Keys are the SgmParams field names (sdk/stereo/.../sgm_params.h), and `u` for
// uniqueness_ratio: p1, p2, adaptive_p2 (0/1), adaptive_p2_scale, uniqueness_ratio,
// lr_check (0/1), lr_max_diff, speckle_window, speckle_range, median (0/1),
// subpixel (0/1), paths, census (9x7 / cs9x7). Flags also take true/false and on/off;
// integers are decimal digits with an optional '-'. num_disparities and min_disparity
// are not keys: the tools take them from each scene.
//
// Thread-safety: pure functions.
#pragma once

#include <string>
#include <vector>

#include "depthcue/stereo/sgm_params.h"

namespace depthcue::eval {

/// Sets one field of *p. Returns "" or what is wrong, naming the key: "unknown key
/// q2", "p2: not an integer: x". Range checks are stereo::validate's.
std::string set_sgm_field(stereo::SgmParams* p, const std::string& key, const std::string& value);

/// A decimal int: digits with an optional leading '-', no blanks, no '+', in int's
/// range. False (and *v untouched) otherwise.
bool parse_decimal_int(const std::string& s, int* v);

/// The keys set_sgm_field takes, in the order above.
const std::vector<std::string>& sgm_field_keys();

/// Applies a comma-separated list of key=value pairs to *p, in order, then checks the
/// result with stereo::validate. Returns "" or the first problem: a pair without '=',
/// set_sgm_field's error, or validate's message (which names the field).
std::string apply_sgm_overrides(const std::string& list, stereo::SgmParams* p);

}  // namespace depthcue::eval
