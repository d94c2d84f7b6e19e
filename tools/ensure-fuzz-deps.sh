#!/bin/sh
# Make sure clang and libFuzzer (Debian: clang, libclang-rt-14-dev) are installed.
# As root: installs the missing ones (first without, then with `apt-get update`).
# Not root and something missing: prints SKIPPED with what to install and exits 3.
set -eu
PKGS="clang libclang-rt-14-dev"

have_fuzzer() {
  # clang that links -fsanitize=fuzzer: the compiler alone is not enough (libFuzzer is in
  # the compiler-rt package).
  command -v clang++ >/dev/null 2>&1 || return 1
  tmp=$(mktemp -d)
  printf '%s\n' '#include <cstddef>' '#include <cstdint>' \
    'extern "C" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }' > "$tmp/t.cpp"
  ok=0
  clang++ -fsanitize=fuzzer,address,undefined "$tmp/t.cpp" -o "$tmp/t" >/dev/null 2>&1 || ok=1
  rm -rf "$tmp"
  return $ok
}

have_fuzzer && exit 0

if ! command -v dpkg-query >/dev/null 2>&1; then
  echo "FUZZ SKIPPED: clang++ with libFuzzer (-fsanitize=fuzzer) not found (Debian packages: $PKGS)" >&2
  exit 3
fi

# shellcheck disable=SC2086 # word splitting of the package list is intended
if ! "$(dirname "$0")/install-debian-packages.sh" $PKGS; then
  echo "FUZZ SKIPPED: clang++ with libFuzzer missing" >&2
  exit 3
fi
if ! have_fuzzer; then
  echo "FUZZ SKIPPED: $PKGS are installed, but clang++ -fsanitize=fuzzer does not link" >&2
  exit 3
fi
