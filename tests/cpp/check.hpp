/**
 * @file check.hpp
 * @brief A minimal test harness for the C++ unit tests (one binary per file, run by ctest).
 *
 * TEST(name) { CHECK(cond); CHECK_NEAR(a, b, tol); } and a main() from VIRHC_TEST_MAIN.
 * Failures print file:line and the expression; the exit code is the failure count.
 */
#pragma once

#include <cmath>
#include <cstdio>

namespace virhc_test {

struct Case {
  const char* name;
  void (*fn)();
  Case* next;
};

inline Case*& registry() {
  static Case* head = nullptr;
  return head;
}

inline int& failures() {
  static int count = 0;
  return count;
}

struct Register {
  Case node;
  Register(const char* name, void (*fn)()) : node{name, fn, nullptr} {
    Case** tail = &registry();
    while (*tail) tail = &(*tail)->next;
    *tail = &node;
  }
};

inline int run_all() {
  int cases = 0;
  for (Case* c = registry(); c; c = c->next) {
    const int before = failures();
    c->fn();
    std::printf("%s %s\n", failures() == before ? "ok  " : "FAIL", c->name);
    ++cases;
  }
  std::printf("%d cases, %d failed checks\n", cases, failures());
  return failures() == 0 ? 0 : 1;
}

}  // namespace virhc_test

#define TEST(name)                                                   \
  static void name();                                                \
  static ::virhc_test::Register name##_registered(#name, &name);     \
  static void name()

#define CHECK(cond)                                                                 \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      std::printf("  %s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #cond);        \
      ++::virhc_test::failures();                                                   \
    }                                                                               \
  } while (0)

#define CHECK_NEAR(a, b, tol)                                                                  \
  do {                                                                                         \
    const double va_ = (a), vb_ = (b);                                                         \
    if (!(std::fabs(va_ - vb_) <= (tol))) {                                                    \
      std::printf("  %s:%d: CHECK_NEAR(%s, %s) failed: %.17g vs %.17g (tol %.3g)\n", __FILE__, \
                  __LINE__, #a, #b, va_, vb_, static_cast<double>(tol));                       \
      ++::virhc_test::failures();                                                              \
    }                                                                                          \
  } while (0)

#define VIRHC_TEST_MAIN \
  int main() { return ::virhc_test::run_all(); }
