#include "sim/chunked_column.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>

#include "sim/core/error.h"

namespace photongate::sim {
namespace {

constexpr char kChunkBegin[8] = {'P', 'G', 'C', 'H', 'U', 'N', 'K', '1'};
constexpr char kChunkEnd[8] = {'P', 'G', 'C', 'H', 'E', 'N', 'D', '1'};
constexpr int kMaxColumns = 1024;

}  // namespace

PrecompressedChunks::~PrecompressedChunks() {
    for (std::FILE* f : files_) std::fclose(f);
}

void PrecompressedChunks::add_file(const std::filesystem::path& path) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f)
        throw InputError(path.string(),
                         std::string("cannot open the chunk file: ") + std::strerror(errno));
    files_.push_back(f);
    paths_.push_back(path);
    auto get = [&](void* p, size_t n) {
        if (std::fread(p, 1, n, f) != n) throw InputError(path.string(), "chunk file truncated");
    };
    char tag[8];
    get(tag, 8);
    if (std::memcmp(tag, kChunkBegin, 8) != 0)
        throw InputError(path.string(), "not a photongate chunk file");
    for (uint64_t records = 0;; ++records) {
        get(tag, 8);
        if (std::memcmp(tag, kChunkEnd, 8) == 0) {
            uint64_t n = 0;
            get(&n, 8);
            if (n != records)
                throw InputError(path.string(),
                                 fmt::format("chunk file ends after {} of {} chunks", records, n));
            return;
        }
        int32_t column = 0;
        uint64_t index = 0, bytes = 0;
        std::memcpy(&column, tag, 4);
        get(&index, 8);
        get(&bytes, 8);
        if (column < 0 || column >= kMaxColumns || bytes > (uint64_t(1) << 32))
            throw InputError(path.string(),
                             fmt::format("chunk file corrupt at record {}", records));
        where_[{column, index}] = {files_.size() - 1, uint64_t(std::ftell(f)), bytes};
        if (std::fseek(f, long(bytes), SEEK_CUR) != 0)
            throw InputError(path.string(), "chunk file truncated");
    }
}

std::optional<std::vector<uint8_t>> PrecompressedChunks::find(int column, uint64_t index) const {
    const auto it = where_.find({column, index});
    if (it == where_.end()) return std::nullopt;
    const Where& w = it->second;
    std::vector<uint8_t> bytes(w.bytes);
    if (::pread(::fileno(files_[w.file]), bytes.data(), w.bytes, off_t(w.offset)) !=
        ssize_t(w.bytes))
        throw InputError(paths_[w.file].string(), "cannot read a chunk");
    return bytes;
}

ChunkFileWriter::ChunkFileWriter(const std::filesystem::path& path) : path_(path) {
    file_ = std::fopen(path.c_str(), "wb");
    if (!file_)
        throw InputError(path.string(),
                         std::string("cannot create the chunk file: ") + std::strerror(errno));
    std::setvbuf(file_, nullptr, _IOFBF, size_t(1) << 20);
    put(kChunkBegin, 8);
}

ChunkFileWriter::~ChunkFileWriter() {
    if (file_) std::fclose(file_);
}

void ChunkFileWriter::put(const void* data, size_t bytes) {
    if (bytes && std::fwrite(data, 1, bytes, file_) != bytes)
        throw InputError(path_.string(),
                         std::string("cannot write the chunk file: ") + std::strerror(errno));
}

ChunkOutput ChunkFileWriter::output(int column) {
    return [this, column](uint64_t index, std::span<const uint8_t> bytes, uint64_t) {
        const int32_t c[2] = {column, 0};
        const uint64_t n = bytes.size();
        put(c, 8), put(&index, 8), put(&n, 8), put(bytes.data(), bytes.size());
        ++records_;
    };
}

void ChunkFileWriter::finish() {
    put(kChunkEnd, 8);
    put(&records_, 8);
    const bool ok = std::fflush(file_) == 0;
    std::fclose(file_);
    file_ = nullptr;
    if (!ok) throw InputError(path_.string(), "cannot write the chunk file");
}

}  // namespace photongate::sim
