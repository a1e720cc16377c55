// Surface photons of one pulse and the kd-tree over them (nanoflann). Each stored photon keeps
// its position, the direction it travelled, its weight (real photons it stands for), its
// accrued travel time since emission (double) and the unit surface normal on its incident side,
// so the gather does not leak across thin walls. Storage is structure-of-arrays; clear() keeps
// capacity, so one PhotonMap serves pulse after pulse without reallocating.
// Not thread-safe while building; concurrent queries after build() are safe.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <memory>
#include <vector>

namespace photongate::sim {

struct PhotonStore {
    std::vector<double> x, y, z;    // ENU, m
    std::vector<float> dx, dy, dz;  // direction of travel (unit, ENU)
    std::vector<float> nx, ny, nz;  // unit normal on the incident side (ENU)
    std::vector<double> weight;     // real photons
    std::vector<double> time_s;     // travel time from emission to this interaction
    std::vector<uint16_t> material;
    std::vector<uint8_t> bounce;  // 0 = first surface hit

    size_t size() const { return x.size(); }
    void clear();
    void push(const glm::dvec3& p, const glm::dvec3& dir, const glm::dvec3& n, double w, double t,
              uint16_t mat, uint8_t bounce_index);
    void append(const PhotonStore& o);
};

class PhotonMap {
  public:
    PhotonMap();
    ~PhotonMap();
    PhotonMap(const PhotonMap&) = delete;
    PhotonMap& operator=(const PhotonMap&) = delete;

    PhotonStore& store() { return store_; }
    const PhotonStore& store() const { return store_; }
    // (Re)builds the kd-tree over store().
    void build();

    // Indices of the photons within `radius` of p, in a deterministic order. `out` is cleared
    // and refilled; its capacity is reused, so a per-thread vector makes this allocation-free.
    void within(const glm::dvec3& p, double radius, std::vector<uint32_t>& out) const;
    // The k nearest photons within max_radius, nearest first: fills idx/d2 (capacity k) and
    // returns how many were found.
    size_t nearest(const glm::dvec3& p, size_t k, double max_radius, uint32_t* idx,
                   double* d2) const;

  private:
    struct Index;
    PhotonStore store_;
    std::unique_ptr<Index> index_;
};

}  // namespace photongate::sim
