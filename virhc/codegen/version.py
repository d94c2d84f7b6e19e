"""Version of the emitted C interface."""

#: Bumped whenever the emitted interface changes; the C++ runtime static_asserts it.
GENERATOR_VERSION = 2
