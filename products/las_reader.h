// Reading LAS files point by point (LAS 1.0-1.4, formats 0-10; LAZ through products/laz_io).
// Part of products/las_io.h.
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <span>
#include <vector>

#include "products/las_header.h"
#include "products/las_point.h"

namespace photongate::products {

// Streams the points of a LAS file. The constructor reads and checks the header, VLRs, EVLRs
// and CRS against the file size before anything is allocated; any inconsistency is an InputError
// naming the file and the field. Not thread-safe; one reader per thread.
class LasReader {
  public:
    explicit LasReader(const std::filesystem::path& path);
    ~LasReader();
    LasReader(const LasReader&) = delete;
    LasReader& operator=(const LasReader&) = delete;

    const LasHeader& header() const { return header_; }
    // Reads the next point into `p`; false after the last. `extra` is empty or exactly
    // header().extra_bytes_size bytes long and receives the record's extra bytes.
    bool read(LasPoint& p, std::span<uint8_t> extra = {});
    // Reads the remaining points. If `extra` is given it receives their extra bytes, one block
    // of header().extra_bytes_size bytes per point.
    std::vector<LasPoint> read_all(std::vector<uint8_t>* extra = nullptr);
    uint64_t points_read() const { return points_read_; }

  private:
    void fill_buffer();

    std::string name_;
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> file_;
    LasHeader header_;
    std::vector<uint8_t> buffer_;  // whole records
    size_t buffer_pos_ = 0, buffer_end_ = 0;
    uint64_t points_read_ = 0;
};
}  // namespace photongate::products
