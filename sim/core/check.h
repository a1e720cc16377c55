// Invariant checks. PG_CHECK stays in release builds (outside hot loops); PG_DCHECK is removed
// in release builds (inside hot loops). A failed check prints the expression, the values and
// the place, then aborts: it marks a bug in photongate, never bad input (that throws Error).
#pragma once

#include <fmt/format.h>

#include <cstdio>
#include <cstdlib>

namespace photongate::detail {
[[noreturn]] inline void check_failed(const char* expr, const char* file, int line,
                                      const std::string& detail) {
    std::fprintf(stderr, "internal error: check failed: %s (%s) at %s:%d\n", expr, detail.c_str(),
                 file, line);
    std::abort();
}
}  // namespace photongate::detail

#define PG_CHECK(cond)                                                                  \
    do {                                                                                \
        if (!(cond)) ::photongate::detail::check_failed(#cond, __FILE__, __LINE__, ""); \
    } while (0)

// PG_CHECK_OP(a, <, b) prints both operands when it fails.
#define PG_CHECK_OP(a, op, b)                                                          \
    do {                                                                               \
        const auto& pg_a_ = (a);                                                       \
        const auto& pg_b_ = (b);                                                       \
        if (!(pg_a_ op pg_b_))                                                         \
            ::photongate::detail::check_failed(#a " " #op " " #b, __FILE__, __LINE__,  \
                                               fmt::format("{} vs {}", pg_a_, pg_b_)); \
    } while (0)

#ifdef NDEBUG
#define PG_DCHECK(cond) \
    do {                \
    } while (0)
#define PG_DCHECK_OP(a, op, b) \
    do {                       \
    } while (0)
#else
#define PG_DCHECK(cond) PG_CHECK(cond)
#define PG_DCHECK_OP(a, op, b) PG_CHECK_OP(a, op, b)
#endif
