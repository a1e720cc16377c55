// One pixel's input for one pulse, as every detector model sees it: the cube's expected photon
// counts over the gate (a sparse span, zero elsewhere) and the passive background rate.
#pragma once

#include <cstdint>
#include <span>

namespace photongate::detect {

struct PixelInput {
    uint32_t pulse = 0, row = 0, col = 0;
    double gate_start_s = 0.0;  // after emission
    double bin_s = 0.0;         // gate bin width Δ
    uint32_t n_bins = 0;
    uint32_t first_bin = 0;  // span of expected signal photons (may be empty)
    std::span<const float> signal_photons;
    double background_hz = 0.0;  // passive photons per second at the pixel
};

}  // namespace photongate::detect
