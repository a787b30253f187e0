// depthcue sim: the street's procedural textures (see street_textures.cpp).
#pragma once

#include <cstdint>
#include <vector>

#include "layout.h"
#include "texture.h"

namespace depthcue::sim::detail {

/// kTexCount textures indexed by TextureId, generated from `seed`.
std::vector<Texture> make_street_textures(std::uint64_t seed);

}  // namespace depthcue::sim::detail
