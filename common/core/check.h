// Invariant checks that stay in Release builds. A shape or index that does not match would make
// Eigen read or write out of bounds (its own eigen_assert vanishes under NDEBUG, as assert does),
// so every check that guards memory safety is an ATENA_CHECK: a predicted-not-taken branch on the
// hot path, and on failure a message naming the file, line and condition, then abort.
// Inputs from outside (files, the wire, flags) are validated into Status errors long before they
// reach a check; a failing check is a bug of ours, never a user error.
#pragma once

namespace atena::internal {
[[noreturn]] void CheckFailed(const char* file, int line, const char* condition);
}  // namespace atena::internal

#define ATENA_CHECK(cond)                                              \
  (__builtin_expect(static_cast<bool>(cond), 1) ? static_cast<void>(0) \
                                                : ::atena::internal::CheckFailed(__FILE__, __LINE__, #cond))
