// Minimal self-contained unit test framework for the host build (no network, no external package).
// TEST(name) registers a test; CHECK / CHECK_EQ record failures and keep going so one run shows them all.
// The runner ends with "N passed, N failed", the plain summary line CI understands.
#ifndef LP_TEST_FRAMEWORK_H
#define LP_TEST_FRAMEWORK_H

#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

namespace lptest {

struct Case {
  const char* name;
  void (*fn)();
};

inline std::vector<Case>& registry() {
  static std::vector<Case> cases;
  return cases;
}

inline int& failures() {
  static int n = 0;
  return n;
}

struct Registrar {
  Registrar(const char* name, void (*fn)()) { registry().push_back(Case{name, fn}); }
};

inline void fail(const char* file, int line, const std::string& what) {
  ++failures();
  std::fprintf(stderr, "  FAIL %s:%d: %s\n", file, line, what.c_str());
}

template <typename A, typename B>
void check_eq(const A& a, const B& b, const char* ea, const char* eb, const char* file, int line) {
  if (!(a == b)) {
    std::ostringstream os;
    os << ea << " == " << eb << "  (" << +a << " vs " << +b << ")";
    fail(file, line, os.str());
  }
}

inline void check_eq(const std::string& a, const std::string& b, const char* ea, const char* eb,
                     const char* file, int line) {
  if (a != b) fail(file, line, std::string(ea) + " == " + eb + "  (\"" + a + "\" vs \"" + b + "\")");
}

}  // namespace lptest

#define TEST(name)                                                      \
  static void name();                                                   \
  static lptest::Registrar registrar_##name(#name, name);               \
  static void name()

#define CHECK(cond)                                                     \
  do {                                                                  \
    if (!(cond)) lptest::fail(__FILE__, __LINE__, #cond);               \
  } while (0)

#define CHECK_EQ(a, b) lptest::check_eq((a), (b), #a, #b, __FILE__, __LINE__)

#define CHECK_NEAR(a, b, tol)                                                                   \
  do {                                                                                          \
    const double lp_a_ = (a), lp_b_ = (b);                                                      \
    if (!(lp_a_ - lp_b_ <= (tol) && lp_b_ - lp_a_ <= (tol))) {                                  \
      std::ostringstream lp_os_;                                                                \
      lp_os_ << #a << " ~= " << #b << "  (" << lp_a_ << " vs " << lp_b_ << ", tol " << (tol) << ")"; \
      lptest::fail(__FILE__, __LINE__, lp_os_.str());                                           \
    }                                                                                           \
  } while (0)

#endif  // LP_TEST_FRAMEWORK_H
