#pragma once
// Small text helpers for messages (private to the library).
#include <cstdio>
#include <string>

namespace pomona::util {

// v with `digits` decimals ("%.*f"), for reasons and warnings.
inline std::string fixedDecimals(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

}  // namespace pomona::util
