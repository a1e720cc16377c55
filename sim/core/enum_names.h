// The spellings of a closed family, declared once beside its enum: the name a value is written
// as (files, logs, reports), the value a name is read as, and the list a parse error offers. One
// table replaces the switch that named the values and the loop or if-chain that parsed them, so
// adding a value touches the enum and this list. (Nothing ties N to the enum: a value past the
// list is named by the fallback, as an unknown one is.)
//
// The enum's values run from 0 in declaration order and the names are listed in that order:
//     enum class Discriminator : uint8_t { kThreshold, kConstantFraction, kPeak };
//     inline constexpr EnumNames<Discriminator, 3> kDiscriminatorNames{
//         {"threshold", "constant_fraction", "peak"}};
//     kDiscriminatorNames.name(d);                                    // "threshold"
//     kDiscriminatorNames.parse("peak");                              // std::optional
//     r.enumeration("discriminator", d, kDiscriminatorNames, "...");  // a config key
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace photongate {

template <typename E, size_t N>
class EnumNames {
  public:
    // Built at compile time only: a list shorter than N does not compile (the missing names are
    // null), nor does one with a name given twice.
    consteval EnumNames(const char* const (&names)[N]) : names_{} {
        for (size_t i = 0; i < N; ++i) {
            if (!names[i]) throw "EnumNames: fewer names than values";
            names_[i] = names[i];
            for (size_t j = 0; j < i; ++j)
                if (std::string_view(names_[j]) == names_[i]) throw "EnumNames: a name twice";
        }
    }

    // The value's name; `fallback` for a value past the list (an external enum's newer codes).
    constexpr const char* name(E v, const char* fallback = "?") const {
        const auto i = size_t(v);
        return i < N ? names_[i] : fallback;
    }
    constexpr std::optional<E> parse(std::string_view s) const {
        for (size_t i = 0; i < N; ++i)
            if (s == names_[i]) return E(i);
        return std::nullopt;
    }
    std::vector<std::string> names() const { return {names_.begin(), names_.end()}; }
    // "a, b or c", for messages.
    std::string listed() const {
        std::string out;
        for (size_t i = 0; i < N; ++i)
            out += (i == 0 ? "" : i + 1 == N ? " or " : ", ") + std::string(names_[i]);
        return out;
    }
    // Every value, in order (code and tests that cover each one).
    constexpr std::array<E, N> values() const {
        std::array<E, N> out{};
        for (size_t i = 0; i < N; ++i) out[i] = E(i);
        return out;
    }

  private:
    std::array<const char*, N> names_;
};

}  // namespace photongate
