// The POSIX HAL: a tty or pty in raw mode, CLOCK_MONOTONIC.
#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "hal/hal.hpp"
#include "serial_port.hpp"

namespace virhc::posix {

namespace {
int g_fd = -1;
int g_slave_keepalive = -1;

bool make_raw(int fd) {
  termios tio;
  if (tcgetattr(fd, &tio) != 0) return false;
  cfmakeraw(&tio);
  cfsetispeed(&tio, B115200);
  cfsetospeed(&tio, B115200);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  return tcsetattr(fd, TCSANOW, &tio) == 0;
}
}  // namespace

int open_pty(char* slave_path, unsigned size) {
  const int master = posix_openpt(O_RDWR | O_NOCTTY);
  if (master < 0) return -1;
  if (grantpt(master) != 0 || unlockpt(master) != 0) return -1;
  const char* name = ptsname(master);
  if (!name || std::strlen(name) + 1 > size) return -1;
  std::strcpy(slave_path, name);
  // Keep our own handle on the slave: the line discipline lives there (raw mode must
  // be set on it), and while it is open the master never sees a hang-up when the host
  // closes and reopens its side.
  g_slave_keepalive = open(name, O_RDWR | O_NOCTTY);
  if (g_slave_keepalive < 0 || !make_raw(g_slave_keepalive)) return -1;
  const int flags = fcntl(master, F_GETFL);
  fcntl(master, F_SETFL, flags | O_NONBLOCK);
  return master;
}

int open_tty(const char* path) {
  const int fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK);
  if (fd < 0) return -1;
  if (!make_raw(fd)) {
    close(fd);
    return -1;
  }
  return fd;
}

void use_fd(int fd) { g_fd = fd; }

}  // namespace virhc::posix

namespace virhc::hal {

// now_us, mark_time: monotonic_clock.cpp

std::size_t read(std::uint8_t* buf, std::size_t max) {
  const ssize_t n = ::read(posix::g_fd, buf, max);
  return n > 0 ? static_cast<std::size_t>(n) : 0;
}

void write(const std::uint8_t* buf, std::size_t n) {
  // A reader that stopped reading (a host that died while the firmware outlives it) must
  // not stall the loop forever: the watchdog and the parent check run between polls. After
  // kWriteStallMs without progress the rest of the frame is dropped; the receiver sees a
  // broken frame or silence, both of which it handles.
  constexpr int kWriteStallMs = 100;
  int stalled_ms = 0;
  while (n > 0 && stalled_ms < kWriteStallMs) {
    const ssize_t w = ::write(posix::g_fd, buf, n);
    if (w > 0) {
      buf += w;
      n -= static_cast<std::size_t>(w);
      stalled_ms = 0;
    } else if (w < 0 && errno != EAGAIN && errno != EINTR) {
      return;  // the link is gone; the host will notice the silence
    } else {
      pollfd p{posix::g_fd, POLLOUT, 0};
      ::poll(&p, 1, 10);
      stalled_ms += 10;
    }
  }
}

void wait_for_input(std::uint32_t timeout_us) {
  pollfd p{posix::g_fd, POLLIN, 0};
  ::poll(&p, 1, static_cast<int>((timeout_us + 999) / 1000));
}

std::uint32_t stack_high_water_bytes() { return 0; }
std::uint32_t stack_size_bytes() { return 0; }

}  // namespace virhc::hal
