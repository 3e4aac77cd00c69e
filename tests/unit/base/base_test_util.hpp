#pragma once
// Names for shm objects created by the base tests (unique per process and call).

#include <unistd.h>

#include <string>

namespace drift::base::test {

inline std::string uniqueName(const std::string& tag) {
  static int counter = 0;
  return "/drift-test-base-" + tag + "-" + std::to_string(::getpid()) + "-" +
         std::to_string(++counter);
}

}  // namespace drift::base::test
