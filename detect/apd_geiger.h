// Geiger-mode APD array (GmAPD). Per pixel the primary avalanche rate is piecewise constant
// over the gate bins,
//   λ_k = η·f·(s_k/Δ + b) + d          [1/s]   (m_k = λ_k·Δ = η·f·(s_k + b·Δ) + d·Δ per bin),
// η the photon detection efficiency, f the fill factor, s_k the cube's expected photons in bin
// k, b the passive background rate, d the dark count rate. An armed pixel fires at the first
// event of that inhomogeneous Poisson process, sampled exactly by inverting the cumulative
// hazard (Exp(1) draw walked through the bins), so P(first fire in bin k) =
// exp(−Σ_{j<k} m_j)·(1 − exp(−m_k)). After a fire the pixel is dead for τ_d (non-paralyzable;
// the process is memoryless, so the next fire is sampled afresh from the re-arming time); a
// fire triggers each 4-neighbour with the crosstalk probability and, with the afterpulse
// probability, a delayed avalanche of its own after re-arming. All pixels of a pulse are
// processed together in time order (crosstalk couples them). The reported time adds Gaussian
// jitter. Each fire's label is drawn from the shares of signal, background and dark in the rate
// at that instant. Randomness: Rng(seed, pulse, kDetector, pixel). Thread-safe (const).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "detect/detect_records.h"
#include "detect/detector.h"
#include "detect/pixel_input.h"

namespace photongate::detect {

struct GeigerStats {
    uint64_t fires = 0;
    uint64_t by_label[kLabelCount] = {};
    void merge(const GeigerStats& o);
};

// Working memory detect_pulse reuses from pulse to pulse (per-pixel rates, streams, re-arming
// times, the event queue), so a pulse allocates nothing once the buffers have grown: one per
// thread or pulse slot.
class GeigerScratch {
  public:
    GeigerScratch();
    ~GeigerScratch();
    GeigerScratch(GeigerScratch&&) noexcept;
    GeigerScratch& operator=(GeigerScratch&&) noexcept;
    struct Buffers;  // defined in apd_geiger.cpp
    Buffers& buffers() { return *b_; }

  private:
    std::unique_ptr<Buffers> b_;
};

class GeigerApd {
  public:
    GeigerApd(const GeigerConfig& c, uint32_t rows, uint32_t cols)
        : c_(c), rows_(rows), cols_(cols) {}
    // `pixels` holds every pixel of one pulse, row-major. Appends the pulse's detections in
    // pixel order, then time order. (Multi-pulse histograms are accumulated from the detections
    // by the detect stage, in pulse order.)
    void detect_pulse(std::span<const PixelInput> pixels, std::vector<Detection>& out,
                      GeigerStats& stats, GeigerScratch& scratch) const;
    // The same with scratch of its own (allocates per call; for tests and one-off use).
    void detect_pulse(std::span<const PixelInput> pixels, std::vector<Detection>& out,
                      GeigerStats& stats) const;
    const GeigerConfig& config() const { return c_; }

  private:
    GeigerConfig c_;
    uint32_t rows_, cols_;
};

}  // namespace photongate::detect
