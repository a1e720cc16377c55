// The clear atmosphere (DESIGN §3): extinction α (1/m) and volume backscatter β_π (1/(m·sr)),
// either homogeneous or a table by height (ENU up, metres above the scene origin), linear
// between the table's nodes and constant beyond its ends. Extinction gives the Beer–Lambert
// transmission exp(−τ) of every path segment (exact for the piecewise-linear profile:
// τ = |A(z_b) − A(z_a)| · d / |z_b − z_a|, A(z) = ∫ α dz, for a straight segment of length d);
// backscatter feeds the analytic single-scattering return (the Measures equation,
// sim/capture/radiometry_solver.h, AtmosphereSolver). Flat-earth heights: the scene's ENU up
// axis stands for height over the few kilometres a scene spans. Thread-safe (a value type).
#pragma once

#include <cmath>
#include <glm/vec3.hpp>
#include <vector>

#include "sim/core/config.h"

namespace photongate::sim {

class Atmosphere {
  public:
    struct Node {
        double height_m = 0.0, extinction_per_m = 0.0, backscatter_per_m_sr = 0.0;
    };

    Atmosphere() = default;  // vacuum
    static Atmosphere homogeneous(double extinction_per_m, double backscatter_per_m_sr);
    // Nodes by strictly increasing height (at least one).
    static Atmosphere from_layers(std::vector<Node> nodes);

    bool layered() const { return nodes_.size() > 1; }
    // Some extinction somewhere / some backscatter somewhere.
    bool attenuates() const { return max_extinction_ > 0.0; }
    bool backscatters() const { return max_backscatter_ > 0.0; }
    // The homogeneous coefficient (layered: the lowest node's).
    double extinction_per_m() const { return nodes_.empty() ? 0.0 : nodes_[0].extinction_per_m; }

    double extinction_at(double z) const { return interpolate(z, &Node::extinction_per_m); }
    double backscatter_at(double z) const { return interpolate(z, &Node::backscatter_per_m_sr); }
    // Optical depth of the straight segment a → b, d = |b − a| (passed: callers have it).
    double optical_depth(const glm::dvec3& a, const glm::dvec3& b, double d) const {
        if (!layered()) return extinction_per_m() * d;
        return layered_depth(a.z, b.z, d);
    }
    double transmission(const glm::dvec3& a, const glm::dvec3& b, double d) const {
        if (!attenuates()) return 1.0;
        return std::exp(-optical_depth(a, b, d));
    }
    const std::vector<Node>& nodes() const { return nodes_; }

    // Everything at one height in one lookup, for callers that step along a path: α, β_π and
    // A(z) = ∫ α dz; depth() is optical_depth() from two of them.
    struct Column {
        double z = 0.0, extinction_per_m = 0.0, backscatter_per_m_sr = 0.0, cumulative = 0.0;
    };
    Column column(double z) const;
    static double depth(const Column& a, const Column& b, double d) {
        const double dz = b.z - a.z;
        if (std::abs(dz) <= std::max(1e-3, 1e-9 * d))
            return 0.5 * (a.extinction_per_m + b.extinction_per_m) * d;
        return std::abs(b.cumulative - a.cumulative) * d / std::abs(dz);
    }

  private:
    double interpolate(double z, double Node::*field) const;
    double cumulative(double z) const;  // A(z) = ∫_{z_0}^{z} α dz (negative below the first node)
    double layered_depth(double za, double zb, double d) const;

    std::vector<Node> nodes_;     // empty: vacuum; one: homogeneous
    std::vector<double> a_node_;  // A at each node
    double max_extinction_ = 0.0, max_backscatter_ = 0.0;
};

// Reads "scene.atmosphere" (optional; absent = vacuum): either extinction_per_m and
// backscatter_per_m_sr, or "layers" (a table by height), not both.
Atmosphere read_atmosphere(std::optional<ConfigReader> r);

}  // namespace photongate::sim
