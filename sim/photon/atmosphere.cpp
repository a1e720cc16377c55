#include "sim/photon/atmosphere.h"

#include <fmt/format.h>

#include <algorithm>

namespace photongate::sim {

Atmosphere Atmosphere::homogeneous(double extinction_per_m, double backscatter_per_m_sr) {
    return from_layers({Node{0.0, extinction_per_m, backscatter_per_m_sr}});
}

Atmosphere Atmosphere::from_layers(std::vector<Node> nodes) {
    Atmosphere a;
    a.nodes_ = std::move(nodes);
    a.a_node_.assign(a.nodes_.size(), 0.0);
    for (size_t k = 0; k < a.nodes_.size(); ++k) {
        const Node& n = a.nodes_[k];
        a.max_extinction_ = std::max(a.max_extinction_, n.extinction_per_m);
        a.max_backscatter_ = std::max(a.max_backscatter_, n.backscatter_per_m_sr);
        if (k > 0) {
            const Node& p = a.nodes_[k - 1];
            a.a_node_[k] = a.a_node_[k - 1] + 0.5 * (p.extinction_per_m + n.extinction_per_m) *
                                                  (n.height_m - p.height_m);
        }
    }
    return a;
}

double Atmosphere::interpolate(double z, double Node::*field) const {
    if (nodes_.empty()) return 0.0;
    if (nodes_.size() == 1 || z <= nodes_.front().height_m) return nodes_.front().*field;
    if (z >= nodes_.back().height_m) return nodes_.back().*field;
    const auto it = std::upper_bound(nodes_.begin(), nodes_.end(), z,
                                     [](double v, const Node& n) { return v < n.height_m; });
    const Node &hi = *it, &lo = *(it - 1);
    const double f = (z - lo.height_m) / (hi.height_m - lo.height_m);
    return lo.*field + f * (hi.*field - lo.*field);
}

double Atmosphere::cumulative(double z) const {
    const Node& first = nodes_.front();
    if (z <= first.height_m) return first.extinction_per_m * (z - first.height_m);
    const Node& last = nodes_.back();
    if (z >= last.height_m) return a_node_.back() + last.extinction_per_m * (z - last.height_m);
    const size_t k =
        size_t(std::upper_bound(nodes_.begin(), nodes_.end(), z,
                                [](double v, const Node& n) { return v < n.height_m; }) -
               nodes_.begin()) -
        1;
    const Node &lo = nodes_[k], &hi = nodes_[k + 1];
    const double dz = z - lo.height_m,
                 slope = (hi.extinction_per_m - lo.extinction_per_m) / (hi.height_m - lo.height_m);
    return a_node_[k] + dz * (lo.extinction_per_m + 0.5 * slope * dz);
}

Atmosphere::Column Atmosphere::column(double z) const {
    Column col;
    col.z = z;
    if (nodes_.empty()) return col;
    const Node& first = nodes_.front();
    const Node& last = nodes_.back();
    if (nodes_.size() == 1 || z <= first.height_m) {
        col.extinction_per_m = first.extinction_per_m,
        col.backscatter_per_m_sr = first.backscatter_per_m_sr;
        col.cumulative = first.extinction_per_m * (z - first.height_m);
        return col;
    }
    if (z >= last.height_m) {
        col.extinction_per_m = last.extinction_per_m,
        col.backscatter_per_m_sr = last.backscatter_per_m_sr;
        col.cumulative = a_node_.back() + last.extinction_per_m * (z - last.height_m);
        return col;
    }
    const size_t k =
        size_t(std::upper_bound(nodes_.begin(), nodes_.end(), z,
                                [](double v, const Node& n) { return v < n.height_m; }) -
               nodes_.begin()) -
        1;
    const Node &lo = nodes_[k], &hi = nodes_[k + 1];
    const double dz = z - lo.height_m, f = dz / (hi.height_m - lo.height_m);
    col.extinction_per_m = lo.extinction_per_m + f * (hi.extinction_per_m - lo.extinction_per_m);
    col.backscatter_per_m_sr =
        lo.backscatter_per_m_sr + f * (hi.backscatter_per_m_sr - lo.backscatter_per_m_sr);
    col.cumulative = a_node_[k] + dz * 0.5 * (lo.extinction_per_m + col.extinction_per_m);
    return col;
}

double Atmosphere::layered_depth(double za, double zb, double d) const {
    const double dz = zb - za;
    // A level segment (|dz| below a millimetre, or 1e-9 of its length): α at its middle height
    // times its length, exact for a linear profile; A's difference would cancel there.
    if (std::abs(dz) <= std::max(1e-3, 1e-9 * d)) return extinction_at(0.5 * (za + zb)) * d;
    return std::abs(cumulative(zb) - cumulative(za)) * d / std::abs(dz);
}

Atmosphere read_atmosphere(std::optional<ConfigReader> r) {
    if (!r) return {};
    if (r->has("layers")) {
        for (const char* k : {"extinction_per_m", "backscatter_per_m_sr"})
            if (r->has(k))
                r->fail(k, "give either the homogeneous coefficients or \"layers\", not both");
        std::vector<Atmosphere::Node> nodes;
        for (ConfigReader l : r->objects("layers", 1,
                                         "the atmosphere by height: nodes, linear between them, "
                                         "constant beyond the ends")) {
            Atmosphere::Node n;
            n.height_m = l.meters("height_m", std::nullopt, Range::closed(-1e4, 1e5),
                                  "height of the node above the scene origin (ENU up)")
                             .value();
            n.extinction_per_m = l.number("extinction_per_m", 0.0, Range::closed(0.0, 1.0),
                                          "extinction coefficient α at this height");
            n.backscatter_per_m_sr = l.number("backscatter_per_m_sr", 0.0, Range::closed(0.0, 1.0),
                                              "volume backscatter coefficient β_π at this height");
            if (!nodes.empty() && !(n.height_m > nodes.back().height_m))
                l.fail("height_m", fmt::format("{} m is not above the previous node's {} m; "
                                               "expected strictly increasing heights",
                                               n.height_m, nodes.back().height_m));
            nodes.push_back(n);
        }
        return Atmosphere::from_layers(std::move(nodes));
    }
    const double alpha = r->number("extinction_per_m", 0.0, Range::closed(0.0, 1.0),
                                   "extinction coefficient α of the homogeneous atmosphere");
    const double beta = r->number("backscatter_per_m_sr", 0.0, Range::closed(0.0, 1.0),
                                  "volume backscatter coefficient β_π");
    return Atmosphere::homogeneous(alpha, beta);
}

}  // namespace photongate::sim
