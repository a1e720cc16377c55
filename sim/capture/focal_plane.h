// The receiver: aperture, optics transmission, pose in the instrument frame, and a focal plane
// of rows × cols pixels. The focal plane is flat (a pinhole model): pixel (r, c) covers tangent
// coordinates u ∈ [(r − rows/2)·ifov_x, (r + 1 − rows/2)·ifov_x] along rx +x and
// v ∈ [(c − cols/2)·ifov_y, (c + 1 − cols/2)·ifov_y] along rx +y; the direction of (u, v) is
// normalize(u, v, 1) and a patch du·dv subtends dΩ = du·dv·cos³θ. On axis Ω_pix = ifov_x·ifov_y.
#pragma once

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "sim/core/config.h"

namespace photongate::sim {

struct FocalPlane {
    uint32_t rows = 1, cols = 1;
    double ifov_x_rad = 50e-6, ifov_y_rad = 50e-6;

    double u_of(double row) const { return (row - 0.5 * rows) * ifov_x_rad; }
    double v_of(double col) const { return (col - 0.5 * cols) * ifov_y_rad; }
    // Unit line of sight (rx frame) through fractional position (row, col); (r + 0.5, c + 0.5) is
    // the centre of pixel (r, c).
    glm::dvec3 los_rx(double row, double col) const;
    uint32_t pixels() const { return rows * cols; }
};

struct ReceiverConfig {
    double aperture_diameter_m = 0.1;
    double optics_transmission = 1.0;
    double filter_bandwidth_m = 0.0;  // optical filter's bandwidth; 0: not given (no sun allowed)
    glm::dvec3 position_instr{0.0};
    glm::dquat q_instr_from_rx{1, 0, 0, 0};
    FocalPlane focal_plane;

    double aperture_area_m2() const {
        return 0.25 * 3.14159265358979323846 * aperture_diameter_m * aperture_diameter_m;
    }
};

ReceiverConfig read_receiver(ConfigReader r);

}  // namespace photongate::sim
