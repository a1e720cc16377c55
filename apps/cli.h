// The photongate command line as a function: the binary's main() and the Python module
// (apps/python) both call it, so a command given from Python is parsed, validated and run by
// exactly the code the CLI runs.
#pragma once

#include <string>
#include <vector>

namespace photongate::app {

// Runs `photongate ARGS...` (args without the program name) in this process. Returns the
// command's exit status (0 also for help and --version, whose text goes to stdout). Errors are
// thrown, not printed: photongate::Error (UsageError for a bad command line, ConfigError,
// InputError, ExternalError) and anything else the command throws.
int run_command_line(const std::vector<std::string>& args);

}  // namespace photongate::app
