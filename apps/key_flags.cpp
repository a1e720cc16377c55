#include "apps/key_flags.h"

#include <nlohmann/json.hpp>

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
    for (size_t i = 0; i < flags.size(); ++i) {
        const KeyFlag& f = flags[i];
        const std::string key = f.key;
        if (f.kind == KeyFlag::kSwitch) {
            if (!v.switches[i]) continue;
            // A switch with keys under it in the table turns that object on.
            bool parent = false;
            for (const KeyFlag& g : flags)
                parent = parent || std::string_view(g.key).starts_with(key + ".");
            doc.apply_override(key + (parent ? "={}" : "=true"));
            continue;
        }
        if (v.values[i].empty()) continue;
        doc.apply_override(
            key + "=" +
            (f.kind == KeyFlag::kString ? nlohmann::json(v.values[i]).dump() : v.values[i]));
    }
    const std::string prefix = std::string(section) + ".";
    for (const std::string& s : sets)
        doc.apply_override(s.rfind(prefix, 0) == 0 ? s.substr(prefix.size()) : s);
    return doc;
}

}  // namespace photongate::app
