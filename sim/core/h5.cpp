#include "sim/core/h5.h"

#include <fmt/format.h>
#include <hdf5.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <mutex>
#include <optional>
#include <span>

#include "sim/core/default_init_allocator.h"
#include "sim/core/error.h"

namespace photongate::h5 {
namespace {

void silence_hdf5() {
    static std::once_flag once;
    std::call_once(once, [] {
        // No HDF5 clean-up at exit: after a failed write (a full disk) the file's close fails
        // and stays pending, and HDF5's exit handler retrying it crashes (1.10.8). Our handles
        // are closed (or their file given up) before exit; the OS reclaims the rest.
        H5dont_atexit();
        H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    });
}

// The innermost message of HDF5's error stack, for our messages.
std::string hdf5_message() {
    std::string msg;
    H5Ewalk2(
        H5E_DEFAULT, H5E_WALK_DOWNWARD,
        [](unsigned n, const H5E_error2_t* e, void* data) -> herr_t {
            auto* m = static_cast<std::string*>(data);
            if (e->desc && *e->desc) *m = e->desc;
            return 0;
        },
        &msg);
    H5Eclear2(H5E_DEFAULT);
    return msg.empty() ? "unknown HDF5 error" : msg;
}

// The memory and file types of each Type, listed in its order. Files are little-endian on disk
// whatever the host. (HDF5's type ids are run-time values, so the lists are built per call.)
static_assert(int(Type::kF64) == 7, "a Type was added: list it in native() and stored()");
hid_t native(Type t) {
    const hid_t by_type[] = {H5T_NATIVE_UINT8,  H5T_NATIVE_UINT16, H5T_NATIVE_UINT32,
                             H5T_NATIVE_UINT64, H5T_NATIVE_INT32,  H5T_NATIVE_INT64,
                             H5T_NATIVE_FLOAT,  H5T_NATIVE_DOUBLE};
    return by_type[size_t(t)];
}
hid_t stored(Type t) {
    const hid_t by_type[] = {H5T_STD_U8LE,  H5T_STD_U16LE, H5T_STD_U32LE,  H5T_STD_U64LE,
                             H5T_STD_I32LE, H5T_STD_I64LE, H5T_IEEE_F32LE, H5T_IEEE_F64LE};
    return by_type[size_t(t)];
}

[[noreturn]] void fail_write(const std::string& file, const std::string& call,
                             const std::string& what) {
    std::string msg = hdf5_message();
    // HDF5's low-level message is a multi-line dump (time, descriptor, buffer address); the
    // system's reason is what the user needs.
    if (const auto at = msg.find("error message = '"); at != std::string::npos) {
        const auto from = at + 17, to = msg.find('\'', from);
        msg = "write failed: " +
              msg.substr(from, to == std::string::npos ? std::string::npos : to - from);
    }
    throw ExternalError("hdf5", call, fmt::format("{}: {}: {}", file, what, msg));
}
[[noreturn]] void fail_read(const std::string& file, const std::string& what) {
    throw InputError(file, fmt::format("{} ({})", what, hdf5_message()));
}

}  // namespace

Handle& Handle::operator=(Handle&& o) noexcept {
    if (this != &o) {
        this->~Handle();
        id_ = o.id_;
        o.id_ = -1;
    }
    return *this;
}

Handle::~Handle() {
    if (id_ < 0) return;
    switch (H5Iget_type(id_)) {
        case H5I_FILE:
            H5Fclose(id_);
            break;
        case H5I_GROUP:
            H5Gclose(id_);
            break;
        case H5I_DATASET:
            H5Dclose(id_);
            break;
        case H5I_DATASPACE:
            H5Sclose(id_);
            break;
        case H5I_ATTR:
            H5Aclose(id_);
            break;
        case H5I_DATATYPE:
            H5Tclose(id_);
            break;
        case H5I_GENPROP_LST:
            H5Pclose(id_);
            break;
        default:
            break;
    }
    id_ = -1;
}

File File::create(const std::filesystem::path& path) {
    silence_hdf5();
    auto name = std::make_shared<const std::string>(path.string());
    Handle fcpl(H5Pcreate(H5P_FILE_CREATE));
    H5Pset_obj_track_times(fcpl.id(), false);
    const hid_t f = H5Fcreate(name->c_str(), H5F_ACC_TRUNC, fcpl.id(), H5P_DEFAULT);
    if (f < 0) fail_write(*name, "H5Fcreate", "cannot create file");
    return File(Handle(f), name);
}

File File::open(const std::filesystem::path& path) {
    silence_hdf5();
    auto name = std::make_shared<const std::string>(path.string());
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) throw InputError(*name, "no such file");
    if (H5Fis_hdf5(name->c_str()) <= 0) {
        H5Eclear2(H5E_DEFAULT);
        throw InputError(*name, "not an HDF5 file (or truncated)");
    }
    const hid_t f = H5Fopen(name->c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) fail_read(*name, "cannot open HDF5 file");
    return File(Handle(f), name);
}

void File::flush() {
    if (H5Fflush(h_.id(), H5F_SCOPE_GLOBAL) < 0) fail_write(*file_, "H5Fflush", "flush failed");
}

void File::close() {
    h_ = Handle();
}

Location Location::create_group(const std::string& name) {
    Handle gcpl(H5Pcreate(H5P_GROUP_CREATE));
    H5Pset_obj_track_times(gcpl.id(), false);
    const hid_t g = H5Gcreate2(h_.id(), name.c_str(), H5P_DEFAULT, gcpl.id(), H5P_DEFAULT);
    if (g < 0) fail_write(*file_, "H5Gcreate2", "group " + name);
    return Location(Handle(g), file_);
}

Location Location::open_group(const std::string& name) const {
    if (!exists(name)) throw InputError(*file_, "missing group /" + name);
    const hid_t g = H5Gopen2(h_.id(), name.c_str(), H5P_DEFAULT);
    if (g < 0) fail_read(*file_, "cannot open group " + name);
    return Location(Handle(g), file_);
}

bool Location::exists(const std::string& name) const {
    const htri_t r = H5Lexists(h_.id(), name.c_str(), H5P_DEFAULT);
    H5Eclear2(H5E_DEFAULT);
    return r > 0;
}

bool Location::has_attr(const std::string& name) const {
    return H5Aexists(h_.id(), name.c_str()) > 0;
}

namespace {
// Attributes are replaced when written again (n_pulses, complete at the end of a cube).
void drop_attr(hid_t loc, const std::string& name) {
    if (H5Aexists(loc, name.c_str()) > 0) H5Adelete(loc, name.c_str());
}

// Numbers as an attribute, stored as `file_type` and given in memory as `mem_type`: a scalar,
// or a 1-D array of `count` values.
void write_number_attr(hid_t loc, const std::string& file, const std::string& name, hid_t file_type,
                       hid_t mem_type, const void* values, std::optional<hsize_t> count) {
    drop_attr(loc, name);
    Handle space(count ? H5Screate_simple(1, &*count, nullptr) : H5Screate(H5S_SCALAR));
    Handle a(H5Acreate2(loc, name.c_str(), file_type, space.id(), H5P_DEFAULT, H5P_DEFAULT));
    // An empty array has no buffer to write (H5Awrite refuses a null one).
    if (!a.valid() || (count != 0 && H5Awrite(a.id(), mem_type, values) < 0))
        fail_write(file, "H5Awrite", "attribute " + name);
}
}  // namespace

void Location::write_attr(const std::string& name, const std::string& value) {
    drop_attr(h_.id(), name);
    Handle type(H5Tcopy(H5T_C_S1));
    H5Tset_size(type.id(), std::max<size_t>(1, value.size()));
    H5Tset_cset(type.id(), H5T_CSET_UTF8);
    Handle space(H5Screate(H5S_SCALAR));
    Handle a(H5Acreate2(h_.id(), name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT));
    if (!a.valid()) fail_write(*file_, "H5Acreate2", "attribute " + name);
    const std::string padded = value.empty() ? std::string(1, '\0') : value;
    if (H5Awrite(a.id(), type.id(), padded.data()) < 0)
        fail_write(*file_, "H5Awrite", "attribute " + name);
}

void Location::write_attr(const std::string& name, int64_t value) {
    write_number_attr(h_.id(), *file_, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value, {});
}

void Location::write_attr(const std::string& name, double value) {
    write_number_attr(h_.id(), *file_, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value, {});
}

void Location::write_attr(const std::string& name, const std::vector<double>& values) {
    write_number_attr(h_.id(), *file_, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, values.data(),
                      values.size());
}

namespace {
Handle open_attr(hid_t loc, const std::string& name, const std::string& file) {
    if (H5Aexists(loc, name.c_str()) <= 0)
        throw InputError(file, "missing attribute '" + name + "'");
    Handle a(H5Aopen(loc, name.c_str(), H5P_DEFAULT));
    if (!a.valid()) throw InputError(file, "cannot open attribute '" + name + "'");
    return a;
}

// Every value of a number attribute, converted to `mem_type` (a scalar is one value).
template <typename T>
std::vector<T> read_number_attr(hid_t loc, const std::string& name, const std::string& file,
                                hid_t mem_type, const char* expected) {
    Handle a = open_attr(loc, name, file);
    Handle space(H5Aget_space(a.id()));
    const hssize_t n = H5Sget_simple_extent_npoints(space.id());
    std::vector<T> v(size_t(std::max<hssize_t>(n, 0)));
    if (n < 0 || (n > 0 && H5Aread(a.id(), mem_type, v.data()) < 0))
        fail_read(file, fmt::format("attribute '{}' is not {}", name, expected));
    return v;
}

// A number attribute that must hold exactly one value (a larger array would otherwise be
// read past the one value's storage); `expected` names it ("an integer", "a number").
template <typename T>
T read_one_number_attr(hid_t loc, const std::string& name, const std::string& file, hid_t mem_type,
                       const char* expected) {
    const std::vector<T> v = read_number_attr<T>(loc, name, file, mem_type, expected);
    if (v.size() != 1)
        throw InputError(file, fmt::format("attribute '{}' holds {} values, expected {} alone",
                                           name, v.size(), expected));
    return v[0];
}
}  // namespace

std::string Location::attr_string(const std::string& name) const {
    Handle a = open_attr(h_.id(), name, *file_);
    Handle type(H5Aget_type(a.id()));
    if (H5Tget_class(type.id()) != H5T_STRING)
        throw InputError(*file_, "attribute '" + name + "' is not a string");
    if (H5Tis_variable_str(type.id()) > 0) {
        Handle mem(H5Tcopy(H5T_C_S1));
        H5Tset_size(mem.id(), H5T_VARIABLE);
        H5Tset_cset(mem.id(), H5Tget_cset(type.id()));
        char* s = nullptr;
        if (H5Aread(a.id(), mem.id(), &s) < 0) fail_read(*file_, "cannot read attribute " + name);
        std::string out = s ? s : "";
        H5free_memory(s);
        return out;
    }
    const size_t size = H5Tget_size(type.id());
    std::string out(size, '\0');
    Handle mem(H5Tcopy(H5T_C_S1));
    H5Tset_size(mem.id(), size);
    H5Tset_cset(mem.id(), H5Tget_cset(type.id()));
    if (H5Aread(a.id(), mem.id(), out.data()) < 0)
        fail_read(*file_, "cannot read attribute " + name);
    while (!out.empty() && out.back() == '\0') out.pop_back();
    return out;
}

int64_t Location::attr_int(const std::string& name) const {
    return read_one_number_attr<int64_t>(h_.id(), name, *file_, H5T_NATIVE_INT64, "an integer");
}

double Location::attr_double(const std::string& name) const {
    return read_one_number_attr<double>(h_.id(), name, *file_, H5T_NATIVE_DOUBLE, "a number");
}

std::vector<double> Location::attr_doubles(const std::string& name) const {
    return read_number_attr<double>(h_.id(), name, *file_, H5T_NATIVE_DOUBLE, "a list of numbers");
}

namespace {
// A dataset of `type` over `space`, without time stamps (equal content, equal files); chunked,
// shuffled and deflated at level 4 when `chunk` is given.
Handle create_dataset(hid_t loc, const std::string& file, const std::string& name, Type type,
                      hid_t space, std::span<const hsize_t> chunk) {
    Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
    H5Pset_obj_track_times(dcpl.id(), false);
    if (!chunk.empty()) {
        H5Pset_chunk(dcpl.id(), int(chunk.size()), chunk.data());
        H5Pset_shuffle(dcpl.id());
        H5Pset_deflate(dcpl.id(), 4);
    }
    Handle ds(
        H5Dcreate2(loc, name.c_str(), stored(type), space, H5P_DEFAULT, dcpl.id(), H5P_DEFAULT));
    if (!ds.valid()) fail_write(file, "H5Dcreate2", "dataset " + name);
    return ds;
}
}  // namespace

void Location::write_raw(const std::string& name, const void* data, size_t n, Type type,
                         const std::vector<uint64_t>& dims, bool compress) {
    std::vector<hsize_t> d(dims.begin(), dims.end());
    uint64_t total = 1;
    for (auto x : d) total *= x;
    if (total != n)
        throw Error(
            fmt::format("internal error: dataset {} has {} values for {} cells", name, n, total));
    Handle space(H5Screate_simple(int(d.size()), d.data(), nullptr));
    std::vector<hsize_t> chunk;
    if (compress && total > 0 && total * 4 > 4096) {
        chunk = d;
        // Chunk along the first dimension, ~64k values per chunk.
        uint64_t row = total / std::max<hsize_t>(1, d[0]);
        chunk[0] =
            std::max<hsize_t>(1, std::min<hsize_t>(d[0], 65536 / std::max<uint64_t>(1, row)));
    }
    Handle ds = create_dataset(h_.id(), *file_, name, type, space.id(), chunk);
    if (total > 0 && H5Dwrite(ds.id(), native(type), H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
        fail_write(*file_, "H5Dwrite", "dataset " + name);
}

AppendableDataset Location::create_appendable_raw(const std::string& name, Type type,
                                                  const std::vector<uint64_t>& row_dims,
                                                  uint64_t chunk_rows) {
    std::vector<hsize_t> d{0}, maxd{H5S_UNLIMITED}, chunk{std::max<uint64_t>(1, chunk_rows)};
    uint64_t row_size = 1;
    for (auto x : row_dims) d.push_back(x), maxd.push_back(x), chunk.push_back(x), row_size *= x;
    Handle space(H5Screate_simple(int(d.size()), d.data(), maxd.data()));
    Handle ds = create_dataset(h_.id(), *file_, name, type, space.id(), chunk);
    AppendableDataset a;
    a.ds_ = std::move(ds);
    a.type_ = type;
    a.row_dims_ = row_dims;
    a.row_size_ = row_size;
    a.chunk_rows_ = chunk[0];
    a.name_ = name;
    a.file_ = file_;
    return a;
}

namespace {

// Order-0 entropy of a byte run, bits per byte.
double byte_entropy_bits(const uint8_t* p, size_t n) {
    if (n == 0) return 0.0;
    std::array<uint32_t, 256> count{};
    for (size_t i = 0; i < n; ++i) ++count[p[i]];
    double sum = 0.0;
    for (uint32_t c : count)
        if (c) sum += double(c) * std::log2(double(c));
    return std::log2(double(n)) - sum / double(n);
}

}  // namespace

std::vector<uint8_t> compress_chunk(const void* data, size_t bytes, size_t value_size) {
    // H5Z shuffle: byte j of every value together, then byte j + 1; a tail shorter than one
    // value stays in place at the end. Each byte plane is gathered into one reused buffer and
    // handed to deflate, which copies its input into its own window before it returns, so the
    // shuffled chunk never exists whole.
    // H5Z deflate: one zlib stream, which the dataset's deflate filter inflates, but each byte
    // plane at its own level. A plane of near-random bytes (order-0 entropy above 7.75 bits a
    // byte: the low mantissa bytes of noisy float counts, where deflate gains under 3 % for
    // most of its time) goes in stored blocks; the others at level 4. The choice is a pure
    // function of the chunk, so any rank or thread makes the same bytes.
    const auto* in = static_cast<const uint8_t*>(data);
    const size_t n = value_size > 1 ? bytes / value_size : 0;
    const size_t planes = value_size > 1 && n ? value_size : 1;
    const size_t plane_bytes = planes > 1 ? n : bytes;
    // Scratch per thread, grown once and never zeroed: every byte used is written first.
    thread_local std::vector<uint8_t, DefaultInitAllocator<uint8_t>> plane, out;
    plane.resize(std::max(plane.size(), bytes - (planes - 1) * plane_bytes));
    // Stored blocks add 5 bytes per 64 KiB and each level change a block boundary.
    out.resize(
        std::max(out.size(), compressBound(uLong(bytes)) + 64 * (planes + 1) + bytes / 8192));
    // One deflate stream per thread, reset per chunk (deflateInit allocates and faults in
    // ~270 KiB each time); after deflateReset and deflateParams to level 4 its state is a fresh
    // deflateInit(4)'s, so the bytes are the same.
    struct Deflater {
        z_stream zs{};
        bool live = false;
        ~Deflater() {
            if (live) deflateEnd(&zs);
        }
    };
    // deflateReset marks the stream fresh (last_flush = -2) from zlib 1.2.12 on, so the
    // deflateParams after it changes the level without emitting anything; older zlib would
    // flush there.
    static_assert(ZLIB_VERNUM >= 0x12c0, "compress_chunk needs zlib 1.2.12 or later");
    thread_local Deflater deflater;
    z_stream& zs = deflater.zs;
    zs.next_out = out.data(), zs.avail_out = uInt(out.size()), zs.avail_in = 0;
    if (!deflater.live) {
        if (deflateInit(&zs, 4) != Z_OK) throw Error("internal error: deflateInit failed");
        deflater.live = true;
    } else if (deflateReset(&zs) != Z_OK || deflateParams(&zs, 4, Z_DEFAULT_STRATEGY) != Z_OK) {
        throw Error("internal error: deflateReset failed");
    }
    zs.next_out = out.data();
    zs.avail_out = uInt(out.size());
    int level = 4;
    bool ok = true;
    for (size_t j = 0; j < planes && ok; ++j) {
        // The last plane carries the tail.
        const size_t len = j + 1 == planes ? bytes - j * plane_bytes : plane_bytes;
        if (planes > 1) {
            for (size_t i = 0; i < n; ++i) plane[i] = in[i * value_size + j];
            if (j + 1 == planes)  // the tail shorter than one value, after the last plane
                std::copy(in + n * value_size, in + bytes, plane.begin() + ptrdiff_t(n));
        } else {
            std::copy(in, in + bytes, plane.begin());
        }
        const int want = byte_entropy_bits(plane.data(), len) > 7.75 ? 0 : 4;
        if (want != level) ok = deflateParams(&zs, want, Z_DEFAULT_STRATEGY) == Z_OK, level = want;
        zs.next_in = plane.data();
        zs.avail_in = uInt(len);
        const int flush = j + 1 == planes ? Z_FINISH : Z_NO_FLUSH;
        const int rc = deflate(&zs, flush);
        ok = ok && (flush == Z_FINISH ? rc == Z_STREAM_END : rc == Z_OK) && zs.avail_in == 0;
    }
    const size_t size = out.size() - zs.avail_out;
    if (!ok) throw Error("internal error: deflate of a chunk failed");
    return std::vector<uint8_t>(out.begin(), out.begin() + ptrdiff_t(size));
}

void AppendableDataset::write_compressed_chunk(uint64_t index, std::span<const uint8_t> bytes,
                                               uint64_t rows_after) {
    std::vector<hsize_t> newdims{rows_after}, offset{index * chunk_rows_};
    for (auto x : row_dims_) newdims.push_back(x), offset.push_back(0);
    if (rows_after > rows_ && H5Dset_extent(ds_.id(), newdims.data()) < 0)
        fail_write(*file_, "H5Dset_extent", "dataset " + name_);
    rows_ = std::max(rows_, rows_after);
    if (H5Dwrite_chunk(ds_.id(), H5P_DEFAULT, 0, offset.data(), bytes.size(), bytes.data()) < 0)
        fail_write(*file_, "H5Dwrite_chunk", "dataset " + name_);
}

void AppendableDataset::append_raw(const void* data, size_t n_values, Type type) {
    if (type != type_ || n_values % row_size_ != 0)
        throw Error(fmt::format("internal error: append to {} with {} values (row size {})", name_,
                                n_values, row_size_));
    const uint64_t n_rows = n_values / row_size_;
    if (n_rows == 0) return;
    std::vector<hsize_t> newdims{rows_ + n_rows}, start{rows_}, count{n_rows};
    for (auto x : row_dims_) newdims.push_back(x), start.push_back(0), count.push_back(x);
    if (H5Dset_extent(ds_.id(), newdims.data()) < 0)
        fail_write(*file_, "H5Dset_extent", "dataset " + name_);
    Handle fspace(H5Dget_space(ds_.id()));
    H5Sselect_hyperslab(fspace.id(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
    Handle mspace(H5Screate_simple(int(count.size()), count.data(), nullptr));
    if (H5Dwrite(ds_.id(), native(type_), mspace.id(), fspace.id(), H5P_DEFAULT, data) < 0)
        fail_write(*file_, "H5Dwrite", "dataset " + name_);
    rows_ += n_rows;
}

std::vector<uint64_t> Location::dims(const std::string& name) const {
    if (!exists(name)) throw InputError(*file_, "missing dataset " + name);
    Handle ds(H5Dopen2(h_.id(), name.c_str(), H5P_DEFAULT));
    if (!ds.valid()) fail_read(*file_, "cannot open dataset " + name);
    Handle space(H5Dget_space(ds.id()));
    const int rank = H5Sget_simple_extent_ndims(space.id());
    std::vector<hsize_t> d(std::max(rank, 0));
    H5Sget_simple_extent_dims(space.id(), d.data(), nullptr);
    return {d.begin(), d.end()};
}

void Location::read_raw(const std::string& name, Type type, void* ctx,
                        void* (*alloc)(void*, size_t)) const {
    const auto d = dims(name);
    uint64_t total = 1;
    for (auto x : d) total *= x;
    Handle ds(H5Dopen2(h_.id(), name.c_str(), H5P_DEFAULT));
    void* buf = alloc(ctx, total);
    if (total > 0 && H5Dread(ds.id(), native(type), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0)
        fail_read(*file_, "cannot read dataset " + name);
}

void Location::read_rows_raw(const std::string& name, Type type, uint64_t first, uint64_t count,
                             void* out) const {
    const auto d = dims(name);
    if (d.empty() || first + count > d[0])
        throw InputError(*file_, fmt::format("dataset {}: rows [{}, {}) outside its {} rows", name,
                                             first, first + count, d.empty() ? 0 : d[0]));
    if (count == 0) return;
    Handle ds(H5Dopen2(h_.id(), name.c_str(), H5P_DEFAULT));
    std::vector<hsize_t> start(d.size(), 0), cnt(d.begin(), d.end());
    start[0] = first;
    cnt[0] = count;
    Handle fspace(H5Dget_space(ds.id()));
    H5Sselect_hyperslab(fspace.id(), H5S_SELECT_SET, start.data(), nullptr, cnt.data(), nullptr);
    Handle mspace(H5Screate_simple(int(cnt.size()), cnt.data(), nullptr));
    if (H5Dread(ds.id(), native(type), mspace.id(), fspace.id(), H5P_DEFAULT, out) < 0)
        fail_read(*file_, "cannot read dataset " + name);
}

RowReader::RowReader(const Location& where, const std::string& name)
    : dims_(where.dims(name)), name_(name), file_(where.file_) {
    // A chunk cache of 1 MiB per dataset (HDF5's default size) holds four of the largest chunks
    // (256 KiB), enough for reads that go through a file once and straddle chunk edges; 16 MiB
    // per dataset only held chunks never read again (detect on the 1000-pulse GmAPD cube: 1.2 s
    // and 240 MB at 16 MiB, 1.1 s and 185 MB at 1 MiB). 12421 slots (a prime) keep the hash
    // sparse.
    Handle dapl(H5Pcreate(H5P_DATASET_ACCESS));
    H5Pset_chunk_cache(dapl.id(), 12421, 1u << 20, 1.0);
    ds_ = Handle(H5Dopen2(where.h_.id(), name.c_str(), dapl.id()));
    if (!ds_.valid()) fail_read(*file_, "cannot open dataset " + name);
    space_ = Handle(H5Dget_space(ds_.id()));
}

void RowReader::read_raw(Type type, uint64_t first, uint64_t count, void* out) const {
    if (dims_.empty() || first + count > dims_[0])
        throw InputError(*file_, fmt::format("dataset {}: rows [{}, {}) outside its {} rows", name_,
                                             first, first + count, dims_.empty() ? 0 : dims_[0]));
    if (count == 0) return;
    std::vector<hsize_t> start(dims_.size(), 0), cnt(dims_.begin(), dims_.end());
    start[0] = first;
    cnt[0] = count;
    H5Sselect_hyperslab(space_.id(), H5S_SELECT_SET, start.data(), nullptr, cnt.data(), nullptr);
    Handle mspace(H5Screate_simple(int(cnt.size()), cnt.data(), nullptr));
    if (H5Dread(ds_.id(), native(type), mspace.id(), space_.id(), H5P_DEFAULT, out) < 0)
        fail_read(*file_, "cannot read dataset " + name_);
}

}  // namespace photongate::h5
