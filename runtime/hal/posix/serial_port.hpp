/**
 * @file serial_port.hpp
 * @brief Opening the firmware's end of the serial link on a POSIX host.
 */
#pragma once

namespace virhc::posix {

/**
 * @brief Create a pseudo-terminal pair in raw mode.
 * @param[out] slave_path receives the /dev/pts/N path the host opens (>= 64 bytes).
 * @return the master fd the firmware reads and writes, or -1 (errno set).
 */
int open_pty(char* slave_path, unsigned size);

/** @brief Open an existing tty (e.g. one the host created) and put it in raw mode; -1 on error. */
int open_tty(const char* path);

/** @brief The fd the HAL uses from now on. */
void use_fd(int fd);

}  // namespace virhc::posix
