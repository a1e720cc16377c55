// SHA-256 (OpenSSL's libcrypto) for stage keys and input fingerprints of `photongate run`.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace photongate::app {

// Incremental SHA-256; hex() ends it.
class Sha256 {
  public:
    Sha256();
    ~Sha256();
    Sha256(const Sha256&) = delete;
    Sha256& operator=(const Sha256&) = delete;
    // Each field is length-prefixed, so ("ab","c") and ("a","bc") differ.
    Sha256& field(std::string_view bytes);
    void update(const void* data, size_t n);
    std::string hex();

  private:
    void* ctx_;
};

// Hex SHA-256 of a file's bytes; InputError if it cannot be read.
std::string sha256_file(const std::filesystem::path& path);

// The photongate binary: $PHOTONGATE_BINARY when set (the Python module sets it to the binary
// built with it, since this process is then the interpreter), else this process's own
// executable. Stage keys hash it; study starts its runs with it.
std::filesystem::path photongate_binary();

}  // namespace photongate::app
