// A thin RAII layer over the HDF5 C API for photongate's file formats (cube, detections).
// Errors become photongate::InputError (reading) or ExternalError (writing), naming the file
// and the object. Not thread-safe: one thread per file (HDF5 itself is built serial).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

namespace photongate::h5 {

using Id = int64_t;  // hid_t

enum class Type { kU8, kU16, kU32, kU64, kI32, kI64, kF32, kF64 };
// The C++ type of each Type, in its order.
using StoredTypes =
    std::tuple<uint8_t, uint16_t, uint32_t, uint64_t, int32_t, int64_t, float, double>;
template <class T, size_t I = 0>
constexpr Type type_of() {
    static_assert(I < std::tuple_size_v<StoredTypes>, "no HDF5 type for this C++ type");
    if constexpr (std::is_same_v<T, std::tuple_element_t<I, StoredTypes>>)
        return Type(I);
    else
        return type_of<T, I + 1>();
}

// Owns an HDF5 identifier and closes it with the right call.
class Handle {
  public:
    Handle() = default;
    explicit Handle(Id id) : id_(id) {}
    Handle(Handle&& o) noexcept : id_(o.id_) { o.id_ = -1; }
    Handle& operator=(Handle&& o) noexcept;
    Handle(const Handle&) = delete;
    Handle& operator=(const Handle&) = delete;
    ~Handle();
    Id id() const { return id_; }
    bool valid() const { return id_ >= 0; }

  private:
    Id id_ = -1;
};

// A dataset that grows along its first dimension (chunked, shuffle + deflate).
class AppendableDataset {
  public:
    AppendableDataset() = default;
    template <class T>
    void append(std::span<const T> values) {
        append_raw(values.data(), values.size(), type_of<T>());
    }
    uint64_t rows() const { return rows_; }
    uint64_t chunk_rows() const { return chunk_rows_; }
    uint64_t row_size() const { return row_size_; }
    // Writes chunk `index` (rows [index·chunk_rows, (index + 1)·chunk_rows)) as bytes that
    // compress_chunk() made from the whole chunk, zero-padded past the last row, and grows the
    // dataset to `rows_after` rows. Chunks are compressed anywhere (in parallel) and written
    // here, serially, in index order; reading them back is plain HDF5 (the filters are the
    // dataset's own).
    void write_compressed_chunk(uint64_t index, std::span<const uint8_t> bytes,
                                uint64_t rows_after);

  private:
    friend class Location;
    void append_raw(const void* data, size_t n_values, Type type);
    Handle ds_;
    Type type_ = Type::kF32;
    std::vector<uint64_t> row_dims_;  // dims after the first
    uint64_t row_size_ = 1, rows_ = 0, chunk_rows_ = 1;
    std::string name_;
    std::shared_ptr<const std::string> file_;
};

class Location;

// The filters of every chunked dataset written here (byte shuffle by value size, then deflate),
// applied to `bytes` bytes of values of `value_size` bytes: a standard deflate stream in which
// near-random byte planes are stored and the others compressed at level 4 (h5.cpp). Pure and
// thread-safe: no HDF5 call, so chunks can be compressed on worker threads.
std::vector<uint8_t> compress_chunk(const void* data, size_t bytes, size_t value_size);

// Reads row ranges of one dataset, keeping it open between reads so HDF5's chunk cache holds the
// decompressed chunks: reading pulse after pulse through Location::read_rows reopens the dataset
// and inflates a whole chunk for every call.
class RowReader {
  public:
    RowReader() = default;
    RowReader(const Location& where, const std::string& name);
    template <class T>
    void read(uint64_t first, uint64_t count, T* out) const {
        read_raw(type_of<T>(), first, count, out);
    }
    uint64_t rows() const { return dims_.empty() ? 0 : dims_[0]; }

  private:
    void read_raw(Type type, uint64_t first, uint64_t count, void* out) const;
    Handle ds_, space_;
    std::vector<uint64_t> dims_;
    std::string name_;
    std::shared_ptr<const std::string> file_;
};

// A file or group.
class Location {
  public:
    Location() = default;
    Location create_group(const std::string& name);
    Location open_group(const std::string& name) const;
    bool exists(const std::string& name) const;

    void write_attr(const std::string& name, const std::string& value);
    void write_attr(const std::string& name, int64_t value);
    void write_attr(const std::string& name, double value);
    void write_attr(const std::string& name, const std::vector<double>& values);
    bool has_attr(const std::string& name) const;
    std::string attr_string(const std::string& name) const;
    int64_t attr_int(const std::string& name) const;
    double attr_double(const std::string& name) const;
    std::vector<double> attr_doubles(const std::string& name) const;

    template <class T>
    void write(const std::string& name, std::span<const T> data, const std::vector<uint64_t>& dims,
               bool compress = true) {
        write_raw(name, data.data(), data.size(), type_of<T>(), dims, compress);
    }
    template <class T>
    AppendableDataset create_appendable(const std::string& name,
                                        const std::vector<uint64_t>& row_dims,
                                        uint64_t chunk_rows) {
        return create_appendable_raw(name, type_of<T>(), row_dims, chunk_rows);
    }
    std::vector<uint64_t> dims(const std::string& name) const;
    template <class T>
    std::vector<T> read(const std::string& name) const {
        std::vector<T> out;
        read_raw(name, type_of<T>(), &out, [](void* v, size_t n) {
            auto* vec = static_cast<std::vector<T>*>(v);
            vec->resize(n);
            return static_cast<void*>(vec->data());
        });
        return out;
    }
    // Rows [first, first + count) along the first dimension into out (count · row_size values).
    template <class T>
    void read_rows(const std::string& name, uint64_t first, uint64_t count, T* out) const {
        read_rows_raw(name, type_of<T>(), first, count, out);
    }
    const std::string& file_name() const { return *file_; }

  protected:
    friend class RowReader;
    Location(Handle h, std::shared_ptr<const std::string> file)
        : h_(std::move(h)), file_(std::move(file)) {}
    void write_raw(const std::string& name, const void* data, size_t n, Type type,
                   const std::vector<uint64_t>& dims, bool compress);
    AppendableDataset create_appendable_raw(const std::string& name, Type type,
                                            const std::vector<uint64_t>& row_dims,
                                            uint64_t chunk_rows);
    void read_raw(const std::string& name, Type type, void* ctx,
                  void* (*alloc)(void*, size_t)) const;
    void read_rows_raw(const std::string& name, Type type, uint64_t first, uint64_t count,
                       void* out) const;
    Handle h_;
    std::shared_ptr<const std::string> file_;
};

class File : public Location {
  public:
    // Creates (truncates) a file for writing.
    static File create(const std::filesystem::path& path);
    // Opens an existing file read-only; a missing or non-HDF5 file is an InputError.
    static File open(const std::filesystem::path& path);
    void flush();
    void close();

  private:
    using Location::Location;
};

}  // namespace photongate::h5
