// Ground classification (PCL's approximate progressive morphological filter, Zhang et al. 2003,
// on a grid of `cell_size`): the production filter; PCL's exact ProgressiveMorphologicalFilter is
// ~50× slower (STACK.md: 76 s for 300 k points) and serves as a reference in tests.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <vector>

namespace photongate::products {

struct GroundParams {
    double cell_size = 1.0;         // grid cell of the morphological opening, CRS units
    double max_window_size = 20.0;  // largest structure to remove (buildings, trees)
    double slope = 1.0;             // terrain slope (rise over run) the filter tolerates
    double initial_distance = 0.5;  // height above the opened surface still called ground
    double max_distance = 3.0;
    bool exact = false;  // PCL's exact filter (reference; slow)
};

// 1 for ground points, 0 otherwise.
std::vector<uint8_t> classify_ground(const std::vector<glm::dvec3>& points, const GroundParams& p);

}  // namespace photongate::products
