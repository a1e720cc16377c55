// photongate's exception types. Only apps/ catches them; library code never exits.
// Messages start in lower case, carry no trailing period, and give numbers with units.
#pragma once

#include <stdexcept>
#include <string>

namespace photongate {

// Base of all photongate errors; what() is the full one-line message.
class Error : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
    virtual int exit_code() const { return 3; }
};

// A config value that is missing, unknown, malformed or out of range.
// what(): "config error: FILE: key.path = VALUE: problem, expected RANGE".
class ConfigError : public Error {
  public:
    ConfigError(const std::string& file, const std::string& key_path, const std::string& value,
                const std::string& problem);
    explicit ConfigError(const std::string& message) : Error("config error: " + message) {}
    const std::string& key_path() const { return key_path_; }
    int exit_code() const override { return 1; }

  private:
    std::string key_path_;
};

// A file that is missing, unreadable, truncated or inconsistent.
// what(): "input error: FILE[:record]: problem".
class InputError : public Error {
  public:
    InputError(const std::string& file, const std::string& problem)
        : Error("input error: " + file + ": " + problem) {}
    int exit_code() const override { return 2; }
};

// A third-party library call that failed. what(): "LIBRARY error: CALL: message".
class ExternalError : public Error {
  public:
    ExternalError(const std::string& library, const std::string& call, const std::string& message)
        : Error(library + " error: " + call + ": " + message) {}
    int exit_code() const override { return 2; }
};

// Bad command-line usage (unknown flag, existing output without --overwrite, ...).
class UsageError : public Error {
  public:
    explicit UsageError(const std::string& message) : Error("usage error: " + message) {}
    int exit_code() const override { return 1; }
};

inline ConfigError::ConfigError(const std::string& file, const std::string& key_path,
                                const std::string& value, const std::string& problem)
    : Error("config error: " + file + ": " + key_path + (value.empty() ? "" : " = " + value) +
            ": " + problem),
      key_path_(key_path) {}

}  // namespace photongate
