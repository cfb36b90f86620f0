// Draining a channel Reader in the tests.
#pragma once

#include <vector>

#include "common/service/channel.h"

namespace atena::testing {

// Every sample waiting in `r`, in the order taken; a take that failed (a sample that did not
// decode) is skipped.
template <typename T>
std::vector<T> TakeAll(Reader<T>* r) {
  std::vector<T> out;
  while (auto s = r->TryTake())
    if (s->ok()) out.push_back(s->value().value);
  return out;
}

}  // namespace atena::testing
