// Runs every registered host test; optional argument: a substring to select tests by name.
#include <cstring>

#include "test_framework.h"

int main(int argc, char** argv) {
  const char* filter = argc > 1 ? argv[1] : nullptr;
  int passed = 0, failed = 0;
  for (const lptest::Case& c : lptest::registry()) {
    if (filter && !std::strstr(c.name, filter)) continue;
    const int before = lptest::failures();
    c.fn();
    if (lptest::failures() == before) {
      ++passed;
      std::printf("ok   %s\n", c.name);
    } else {
      ++failed;
      std::printf("FAIL %s\n", c.name);
    }
  }
  std::printf("%d passed, %d failed\n", passed, failed);
  return failed ? 1 : 0;
}
