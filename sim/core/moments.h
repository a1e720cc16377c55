// Mean and variance of weighted samples, or of whole groups (a pulse's return), pooled without
// the Σw·x² − W·mean² cancellation: each addition moves the mean by its share of the difference
// and adds its spread about the new mean (West 1979; Chan, Golub & LeVeque 1983). Arrival times
// 3.3 ms after emission with a 10 ps spread keep their digits this way; the textbook formula
// loses all of them (mean² ≈ 1e-5 s², eps·mean² ≈ 2e-21 s² against a variance of 1e-22 s²).
#pragma once

#include <algorithm>
#include <cmath>

namespace photongate {

// A value type; not thread-safe (one per thread, merged).
class WeightedMoments {
  public:
    // A sample x of weight w ≥ 0.
    void add(double x, double w = 1.0) { merge(w, x, 0.0); }
    // A group of total weight w, mean `mean` and (population) variance `variance`.
    void merge(double w, double mean, double variance) {
        if (!(w > 0)) return;
        const double total = w_ + w, delta = mean - mean_;
        mean_ += delta * (w / total);
        m2_ += w * variance + delta * delta * (w_ * w / total);
        w_ = total;
    }
    void merge(const WeightedMoments& o) { merge(o.w_, o.mean_, o.variance()); }
    double weight() const { return w_; }
    double mean() const { return mean_; }
    // Population variance (Σw·(x − mean)² / W); 0 before any weight.
    double variance() const { return w_ > 0 ? std::max(0.0, m2_ / w_) : 0.0; }
    double std_dev() const { return std::sqrt(variance()); }

  private:
    double w_ = 0.0, mean_ = 0.0, m2_ = 0.0;  // m2: Σw·(x − mean)²
};

}  // namespace photongate
