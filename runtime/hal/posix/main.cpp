// <model>_fw for a POSIX host: the firmware loop on a pty or an existing tty.
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "firmware.hpp"
#include "optimizer.hpp"
#include "serial_port.hpp"

namespace {

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

const char kUsage[] =
    "usage: " VIRHC_FIRMWARE_NAME " (--pty | --port PATH) [--exit-with-parent | --outlive-parent] [--version] [--help]\n"
    "\n"
    "The virhc controller firmware for the model \"" VIRHC_MODEL_NAME "\", host (POSIX) build. It speaks the binary\n"
    "protocol of runtime/protocol.md on a serial line:\n"
    "  --pty               create a pseudo-terminal and print its path as 'PTY /dev/pts/N'\n"
    "                      on stdout; the host opens that path (e.g. with pyserial)\n"
    "  --port PATH         use an existing tty (e.g. one end of a pty the host created)\n"
    "  --exit-with-parent  exit when the process that started " VIRHC_FIRMWARE_NAME " is gone\n"
    "                      (the default with --pty: only the parent was told the pty's path)\n"
    "  --outlive-parent    keep running when the parent is gone (the default with --port:\n"
    "                      the firmware then stands for a board, whose watchdog stops the\n"
    "                      loop when its host goes silent)\n"
    "  --version           print the model, its hash and the horizon capacity\n"
    "Runs until SIGINT/SIGTERM (or the parent's exit, see above).\n";

// The parent is watched by polling getppid() once per loop turn (at most every 20 ms):
// when the parent dies the kernel reparents us, so getppid() changes. This is portable,
// and unlike Linux's PR_SET_PDEATHSIG it does not fire when merely the *thread* that
// forked us ends (Python's subprocess may run in any thread of the host).
pid_t g_parent = 0;  // 0: not watched
bool parent_gone() { return g_parent != 0 && getppid() != g_parent; }

}  // namespace

int main(int argc, char** argv) {
  // Taken first thing, so a parent that dies during start-up is still noticed.
  const pid_t parent_at_start = getppid();
  const char* port = nullptr;
  bool pty = false;
  int exit_with_parent = -1;  // -1: the mode's default
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--pty") == 0) {
      pty = true;
    } else if (std::strcmp(argv[i], "--port") == 0 && i + 1 < argc) {
      port = argv[++i];
    } else if (std::strcmp(argv[i], "--exit-with-parent") == 0) {
      exit_with_parent = 1;
    } else if (std::strcmp(argv[i], "--outlive-parent") == 0) {
      exit_with_parent = 0;
    } else if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (std::strcmp(argv[i], "--version") == 0) {
      std::printf("%s model %s hash %s generator %d horizon capacity %d\n", VIRHC_FIRMWARE_NAME, VIRHC_MODEL_NAME,
                  VIRHC_MODEL_HASH, VIRHC_GENERATOR_VERSION, virhc::kMaxHorizon);
      return 0;
    } else {
      std::fprintf(stderr, VIRHC_FIRMWARE_NAME ": unknown argument '%s'\n\n%s", argv[i], kUsage);
      return 2;
    }
  }
  if (pty == (port != nullptr)) {
    std::fprintf(stderr, VIRHC_FIRMWARE_NAME ": give exactly one of --pty or --port PATH\n\n%s", kUsage);
    return 2;
  }
  if (exit_with_parent < 0) exit_with_parent = pty ? 1 : 0;
  // A parent of 1 means we were started detached (or the parent already died): nothing to watch.
  if (exit_with_parent && parent_at_start > 1) g_parent = parent_at_start;
  int fd;
  if (pty) {
    char path[128];
    fd = virhc::posix::open_pty(path, sizeof path);
    if (fd < 0) {
      std::perror(VIRHC_FIRMWARE_NAME ": cannot create a pty");
      return 1;
    }
    std::printf("PTY %s\n", path);
    std::fflush(stdout);
  } else {
    fd = virhc::posix::open_tty(port);
    if (fd < 0) {
      std::fprintf(stderr, VIRHC_FIRMWARE_NAME ": cannot open %s as a raw tty: %s\n", port, std::strerror(errno));
      return 1;
    }
  }
  virhc::posix::use_fd(fd);
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  // The parent may have gone with the read end of our stdout / stderr pipes: saying why we
  // exit must not kill us by SIGPIPE instead.
  signal(SIGPIPE, SIG_IGN);
  virhc::firmware::init(virhc::firmware::Target::Host);
  while (!g_stop) {
    if (parent_gone()) {
      std::fprintf(stderr, VIRHC_FIRMWARE_NAME ": parent process %d is gone; exiting\n", static_cast<int>(g_parent));
      break;
    }
    virhc::firmware::poll(20000);
  }
  close(fd);
  return 0;
}
