#include "apps/key_flags.h"

#include <nlohmann/json.hpp>

#include "sim/core/error.h"

namespace photongate::app {

std::string flag_of(std::string_view key) {
    std::string f = "--";
    for (char c : key) f += c == '.' || c == '_' ? '-' : c;
    return f;
}

void add_key_flags(std::vector<OptionSpec>& options, std::span<const KeyFlag> flags,
                   KeyFlagValues& v, std::string_view section) {
    for (size_t i = 0; i < flags.size(); ++i) {
        const KeyFlag& f = flags[i];
        const std::string names = flag_of(f.key) + (f.alias ? std::string(",") + f.alias : "");
        const std::string help =
            std::string(f.help) + " [" + std::string(section) + "." + f.key + "]";
        if (f.kind == KeyFlag::kSwitch)
            options.push_back({names, help, &v.switches[i], false});
        else
            options.push_back({names, help, &v.values[i], false});
    }
}

ConfigDocument key_flags_document(std::span<const KeyFlag> flags, const KeyFlagValues& v,
                                  const std::vector<std::string>& sets, std::string_view section,
                                  std::string_view command) {
    ConfigDocument doc =
        ConfigDocument::from_text("{}", "photongate " + std::string(command) + " flags", ".");
    auto has_children = [&](const std::string& key) {
        for (const KeyFlag& g : flags)
            if (std::string_view(g.key).starts_with(key + ".")) return true;
        return false;
    };
    // Objects first (a switch with keys under it), then every other key.
    for (int pass = 0; pass < 2; ++pass)
        for (size_t i = 0; i < flags.size(); ++i) {
            const KeyFlag& f = flags[i];
            const std::string key = f.key;
            const bool object = f.kind == KeyFlag::kSwitch && has_children(key);
            if ((pass == 0) != object) continue;
            if (f.kind == KeyFlag::kSwitch) {
                if (v.switches[i]) doc.apply_override(key + (object ? "={}" : "=true"));
                continue;
            }
            if (v.values[i] == KeyFlagValues::kNotGiven) continue;
            std::string quoted;  // also checks the bytes: messages print the value as JSON
            try {
                quoted = nlohmann::json(v.values[i]).dump();
            } catch (const nlohmann::json::exception&) {
                throw UsageError(flag_of(key) + ": the value is not valid UTF-8 text");
            }
            doc.apply_override(key + "=" + (f.kind == KeyFlag::kString ? quoted : v.values[i]));
        }
    const std::string prefix = std::string(section) + ".";
    for (const std::string& s : sets)
        doc.apply_override(s.rfind(prefix, 0) == 0 ? s.substr(prefix.size()) : s);
    return doc;
}

}  // namespace photongate::app
