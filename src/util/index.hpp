#pragma once
// Element i of a vector indexed by int. The API's fruit, target and point indices are int
// (orders, pick_after, labels); this is the one place their sign conversion is written,
// instead of a static_cast<size_t> at every use.
#include <cstddef>

namespace pomona::util {

template <typename Vector>
decltype(auto) item(Vector& v, int i) {
  return v[static_cast<std::size_t>(i)];
}

}  // namespace pomona::util
