"""virhc host tools: the protocol codec, the transports to a firmware (pty, QEMU, in-process,
serial), the simulated plants, the closed loops, the experiments and the ``virhc`` CLI."""
