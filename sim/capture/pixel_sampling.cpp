#include "sim/capture/pixel_sampling.h"

#include <algorithm>
#include <cmath>

namespace photongate::sim {

AxisDensity::AxisDensity(uint32_t pixels, double lo, double step, double centre, double sigma) {
    knots_.resize(size_t(pixels) * (kCells + 1));
    for (uint32_t k = 0; k < pixels; ++k) {
        const double a = lo + k * step, b = lo + (k + 1) * step;
        double* x = &knots_[size_t(k) * (kCells + 1)];
        x[0] = a, x[kCells] = b;
        for (uint32_t c = 1; c < kCells; ++c)
            x[c] = std::clamp(
                centre + sigma * sample_truncated_normal((a - centre) / sigma, (b - centre) / sigma,
                                                         double(c) / kCells)
                                     .x,
                a, b);
        // Knots must not coincide (a cell of zero width has no density to divide by): far in
        // the tails, where the normal's quantiles crowd at one edge, fall back to uniform.
        bool degenerate = false;
        for (uint32_t c = 0; c < kCells; ++c) degenerate = degenerate || !(x[c + 1] > x[c]);
        if (degenerate)
            for (uint32_t c = 0; c <= kCells; ++c) x[c] = a + (b - a) * double(c) / kCells;
    }
}

}  // namespace photongate::sim
