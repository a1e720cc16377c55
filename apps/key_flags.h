// Command-line flags that are keys of a pipeline section (docs/pipeline.md): `photongate points`
// and `photongate dem` take their options as the pipeline's points and dem sections, read by the
// same readers (read_points_section, read_dem_section), so each option's name, default, range
// and checks are declared once. The flag is the key spelled as a flag (ground.cell_m is
// --ground-cell-m); an older spelling can stay as an alias.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "apps/command.h"
#include "sim/core/config.h"

namespace photongate::app {

struct KeyFlag {
    const char* key;    // in the section
    const char* alias;  // the flag's older spelling, or nullptr
    const char* help;
    enum Kind { kString, kValue, kSwitch } kind;  // a string, a JSON value, a switch (true)
};

// "ground.cell_m" -> "--ground-cell-m".
std::string flag_of(std::string_view key);

// What the flags were given, in the order of their table.
struct KeyFlagValues {
    static constexpr const char* kNotGiven = "\x01";  // no flag sets this (an empty value is given)
    explicit KeyFlagValues(size_t n) : values(n, kNotGiven), switches(new bool[n]()) {}
    std::vector<std::string> values;  // as typed, or kNotGiven
    std::unique_ptr<bool[]> switches;
};

// The flags' options ("[section.key]" appended to each help), targets in `v`.
void add_key_flags(std::vector<OptionSpec>& options, std::span<const KeyFlag> flags,
                   KeyFlagValues& v, std::string_view section);

// The section the flags spell, with --set KEY=VALUE (KEY with or without "section.") applied
// after them; its display name in messages is "photongate COMMAND flags". Strings stay strings
// ("1.4" is a version); values are read as JSON (a number, or text the reader then refuses with
// the key's expected type). A switch with keys under it ("ground") is set to {} before any key
// is, whatever the table's order. Throws UsageError for a value that is not UTF-8.
ConfigDocument key_flags_document(std::span<const KeyFlag> flags, const KeyFlagValues& v,
                                  const std::vector<std::string>& sets, std::string_view section,
                                  std::string_view command);

}  // namespace photongate::app
