// No heap in the control loop: count every allocation after initialization
// across 1200 RHC ticks (and the other controllers) and require zero.
#include <cstdlib>
#include <new>

#include "check.hpp"
#include "closed_loop.hpp"

namespace {
bool g_counting = false;
long g_allocations = 0;
}  // namespace

#if !defined(__SANITIZE_ADDRESS__)
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
#define RAW_MALLOC __libc_malloc
#else
#define RAW_MALLOC std::malloc
#endif

// operator new in every form goes through this one (counted once, not again as malloc).
void* operator new(std::size_t n) {
  if (g_counting) ++g_allocations;
  void* p = RAW_MALLOC(n ? n : 1);
  if (!p) std::abort();
  return p;
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

#if !defined(__SANITIZE_ADDRESS__)
// malloc itself, interposed over glibc's (the sanitizers bring their own).
extern "C" void* malloc(std::size_t n) {
  if (g_counting) ++g_allocations;
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t a, std::size_t b) {
  if (g_counting) ++g_allocations;
  return __libc_calloc(a, b);
}
extern "C" void* realloc(void* p, std::size_t n) {
  if (g_counting) ++g_allocations;
  return __libc_realloc(p, n);
}
#endif

using namespace virhc;

TEST(the_counter_counts) {
  g_counting = true;
  int* p = new int(3);
  void* q = std::malloc(16);
  g_counting = false;
  delete p;
  std::free(q);
#if !defined(__SANITIZE_ADDRESS__)
  CHECK(g_allocations == 2);
#else
  CHECK(g_allocations == 1);
#endif
  g_allocations = 0;
}

TEST(no_allocation_in_1200_control_ticks) {
  static ControlCore core(&virhc_test::fake_clock);
  const ControllerKind kinds[] = {ControllerKind::Rhc, ControllerKind::Lqr, ControllerKind::FullFb,
                                  ControllerKind::Ik};
  long total_ticks = 0;
  for (ControllerKind kind : kinds) {
    ControllerConfig cfg = virhc_test::default_config(kind, 30.0);
    cfg.duration_s = 10.0;
    ConfigError err;
    core.reset();
    g_counting = true;  // configuration and start are part of the loop's life too
    CHECK(core.configure(cfg, &err));
    CHECK(core.start().ok);
    virhc_test::VirtualPlant plant(30.0);
    const int ticks = kind == ControllerKind::Rhc ? 1200 : 300;
    for (int k = 0; k < ticks; ++k) {
      const CommandOut cmd =
          core.on_measurement(static_cast<std::uint32_t>(k), k / 30.0, true, plant.q(), virhc_test::fake_clock());
      core.finish_tick();
      CommandOut wd;
      core.check_watchdog(virhc_test::fake_now(), &wd);
      if (!plant.step(cmd.target)) break;
      ++total_ticks;
    }
    g_counting = false;
  }
  std::printf("  %ld ticks, %ld allocations\n", total_ticks, g_allocations);
  CHECK(total_ticks >= 1000);
  CHECK(g_allocations == 0);
}

VIRHC_TEST_MAIN
