#!/bin/sh
# Line coverage of runtime/protocol, runtime/core and runtime/firmware reached by the fuzz
# corpus: builds the harnesses with -fprofile-instr-generate -fcoverage-mapping (no
# sanitizers) into build-fuzz-cov/, runs every file of the checked-in corpus
# (tests/fuzz/corpus/<harness>/{seeds,regressions}) and of the persistent corpus tools/fuzz.sh
# grew (build-fuzz/corpus/<harness>), and prints llvm-cov's report.
#
#   tools/fuzz-coverage.sh                # summary per file
#   COV_HTML=1 tools/fuzz-coverage.sh     # also build-fuzz-cov/html/index.html
#
# Exit status: 0, 2 a build error, 3 clang / llvm-cov missing (SKIPPED).
set -eu
cd "$(dirname "$0")/.."
COV_BUILD=${COV_BUILD:-build-fuzz-cov}
FUZZ_BUILD=${FUZZ_BUILD:-build-fuzz}
JOBS=${JOBS:-2}
PYTHON=${PYTHON:-.venv/bin/python}

if ! tools/ensure-fuzz-deps.sh; then
  echo "FUZZ COVERAGE SKIPPED: clang++ with libFuzzer missing"
  exit 3
fi
pick() {  # first tool found among the names given
  for t in "$@"; do
    if command -v "$t" >/dev/null 2>&1; then echo "$t"; return 0; fi
  done
  return 1
}
PROFDATA=$(pick llvm-profdata llvm-profdata-14) || { echo "FUZZ COVERAGE SKIPPED: llvm-profdata missing (Debian: llvm)"; exit 3; }
LLVMCOV=$(pick llvm-cov llvm-cov-14) || { echo "FUZZ COVERAGE SKIPPED: llvm-cov missing (Debian: llvm)"; exit 3; }

EIGEN_PREFIX=$("$PYTHON" -c "import sysconfig; print(sysconfig.get_paths()['purelib'] + '/cmeel.prefix')")
if [ ! -f "$COV_BUILD/CMakeCache.txt" ]; then
  GEN=""
  command -v ninja >/dev/null 2>&1 && GEN="-G Ninja"
  # shellcheck disable=SC2086
  cmake -S tests/fuzz -B "$COV_BUILD" $GEN -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_PREFIX_PATH="$EIGEN_PREFIX" -DVIRHC_FUZZ_COVERAGE=ON >/dev/null || exit 2
fi
cmake --build "$COV_BUILD" -j "$JOBS" >"$COV_BUILD/build.log" 2>&1 || { cat "$COV_BUILD/build.log"; exit 2; }

rm -rf "$COV_BUILD/profiles"
mkdir -p "$COV_BUILD/profiles"
objects=""
for h in fuzz_decoders fuzz_firmware; do
  bin="$COV_BUILD/bin/$h"
  dirs=""
  for d in "tests/fuzz/corpus/$h/seeds" "tests/fuzz/corpus/$h/regressions" "$FUZZ_BUILD/corpus/$h"; do
    [ -d "$d" ] && dirs="$dirs $d"
  done
  n=$(find $dirs -type f 2>/dev/null | wc -l)
  echo "$h: running $n corpus files"
  # -merge=1 runs every corpus file once and, after an input that crashes or hangs, goes on
  # in a fresh process from the next one (crashes are tools/fuzz.sh's business). Continuous
  # mode (%c) keeps the counters of the processes that died.
  rm -rf "$COV_BUILD/merge-$h" && mkdir -p "$COV_BUILD/merge-$h" "$COV_BUILD/artifacts"
  # shellcheck disable=SC2086
  LLVM_PROFILE_FILE="$COV_BUILD/profiles/$h.%c%p.profraw" "$bin" -merge=1 -timeout=10 -rss_limit_mb=2048 \
    -artifact_prefix="$COV_BUILD/artifacts/" "$COV_BUILD/merge-$h" $dirs >"$COV_BUILD/$h.log" 2>&1 ||
    echo "$h: the merge run failed (see $COV_BUILD/$h.log)"
  failed=$(grep -c "MERGE-INNER: .*crash\|==.*ERROR: libFuzzer" "$COV_BUILD/$h.log" || true)
  [ "$failed" -gt 0 ] && echo "$h: $failed inputs crashed or hung (tools/fuzz.sh names them); their coverage counts up to the failure"
  objects="$objects -object $bin"
done
"$PROFDATA" merge -sparse "$COV_BUILD"/profiles/*.profraw -o "$COV_BUILD/fuzz.profdata"
first=$(echo "$objects" | awk '{print $2}')
rest=$(echo "$objects" | cut -d' ' -f4-)
ROOT=$(pwd)
# shellcheck disable=SC2086
"$LLVMCOV" report "$first" $rest -instr-profile="$COV_BUILD/fuzz.profdata" \
  "$ROOT/runtime/protocol" "$ROOT/runtime/core" "$ROOT/runtime/firmware"
if [ "${COV_HTML:-0}" = 1 ]; then
  # shellcheck disable=SC2086
  "$LLVMCOV" show "$first" $rest -instr-profile="$COV_BUILD/fuzz.profdata" -format=html \
    -output-dir="$COV_BUILD/html" "$ROOT/runtime/protocol" "$ROOT/runtime/core" "$ROOT/runtime/firmware"
  echo "html: $COV_BUILD/html/index.html"
fi
