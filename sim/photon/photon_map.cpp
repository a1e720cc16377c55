#include "sim/photon/photon_map.h"

#include <nanoflann.hpp>

namespace photongate::sim {

void PhotonStore::clear() {
    for (auto* v : {&x, &y, &z, &weight, &time_s}) v->clear();
    for (auto* v : {&dx, &dy, &dz, &nx, &ny, &nz}) v->clear();
    material.clear();
    bounce.clear();
}

void PhotonStore::push(const glm::dvec3& p, const glm::dvec3& dir, const glm::dvec3& n, double w,
                       double t, uint16_t mat, uint8_t b) {
    x.push_back(p.x), y.push_back(p.y), z.push_back(p.z);
    dx.push_back(float(dir.x)), dy.push_back(float(dir.y)), dz.push_back(float(dir.z));
    nx.push_back(float(n.x)), ny.push_back(float(n.y)), nz.push_back(float(n.z));
    weight.push_back(w);
    time_s.push_back(t);
    material.push_back(mat);
    bounce.push_back(b);
}

void PhotonStore::append(const PhotonStore& o) {
    auto cat = [](auto& a, const auto& b) { a.insert(a.end(), b.begin(), b.end()); };
    cat(x, o.x), cat(y, o.y), cat(z, o.z);
    cat(dx, o.dx), cat(dy, o.dy), cat(dz, o.dz);
    cat(nx, o.nx), cat(ny, o.ny), cat(nz, o.nz);
    cat(weight, o.weight), cat(time_s, o.time_s), cat(material, o.material), cat(bounce, o.bounce);
}

namespace {

// nanoflann dataset adaptor over the SoA positions.
struct StoreAdaptor {
    const PhotonStore* s = nullptr;
    size_t kdtree_get_point_count() const { return s->size(); }
    double kdtree_get_pt(size_t i, size_t dim) const {
        return dim == 0 ? s->x[i] : (dim == 1 ? s->y[i] : s->z[i]);
    }
    template <class BBox>
    bool kdtree_get_bbox(BBox&) const {
        return false;
    }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, StoreAdaptor>,
                                                 StoreAdaptor, 3, uint32_t>;

// A result set that collects every index within radius², without sorting.
struct WithinResultSet {
    double radius2;
    std::vector<uint32_t>* out;
    size_t size() const { return out->size(); }
    bool full() const { return true; }
    bool addPoint(double d2, uint32_t i) {
        if (d2 < radius2) out->push_back(i);
        return true;
    }
    double worstDist() const { return radius2; }
};

}  // namespace

struct PhotonMap::Index {
    StoreAdaptor adaptor;
    Tree tree;
    explicit Index(const PhotonStore* s)
        : adaptor{s},
          tree(3, adaptor,
               nanoflann::KDTreeSingleIndexAdaptorParams(
                   16, nanoflann::KDTreeSingleIndexAdaptorFlags::SkipInitialBuildIndex)) {}
};

PhotonMap::PhotonMap() : index_(std::make_unique<Index>(&store_)) {}
PhotonMap::~PhotonMap() = default;

void PhotonMap::build() {
    index_->tree.buildIndex();
}

void PhotonMap::within(const glm::dvec3& p, double radius, std::vector<uint32_t>& out) const {
    out.clear();
    if (store_.size() == 0) return;
    WithinResultSet rs{radius * radius, &out};
    const double q[3] = {p.x, p.y, p.z};
    index_->tree.findNeighbors(rs, q, nanoflann::SearchParams(32, 0.0f, false));
}

size_t PhotonMap::nearest(const glm::dvec3& p, size_t k, double max_radius, uint32_t* idx,
                          double* d2) const {
    if (store_.size() == 0 || k == 0) return 0;
    nanoflann::KNNResultSet<double, uint32_t, size_t> rs(k);
    rs.init(idx, d2);
    const double q[3] = {p.x, p.y, p.z};
    index_->tree.findNeighbors(rs, q, nanoflann::SearchParams());
    size_t n = rs.size();
    while (n > 0 && d2[n - 1] > max_radius * max_radius) --n;
    return n;
}

}  // namespace photongate::sim
