#!/bin/sh
# Build the libFuzzer harnesses (tests/fuzz, clang + ASan + UBSan) into build-fuzz/, replay
# the checked-in corpus (tests/fuzz/corpus/*/seeds and */regressions) as a regression test,
# then fuzz each harness for FUZZ_SECONDS with a persistent corpus in build-fuzz/corpus/.
#
#   tools/fuzz.sh                      # 600 s per harness
#   FUZZ_SECONDS=30 tools/fuzz.sh      # the short mode of `make test`
#   FUZZ_SECONDS=0 tools/fuzz.sh       # build and replay only
#   tools/fuzz.sh fuzz_firmware        # only the harnesses named
#
# Environment: FUZZ_SECONDS (default 600), FUZZ_REPLAY (1: replay the checked-in corpus first,
# default; 0: fuzz only), FUZZ_JOBS (1 or 2 processes per harness, default 1),
# FUZZ_MERGE (1: minimize the persistent corpus after fuzzing, libFuzzer -merge=1),
# FUZZ_BUILD (default build-fuzz), JOBS (build parallelism, default 2), PYTHON (the venv's).
# Exit status: 0 clean, 1 a crash / failed invariant (the input's path is printed), 2 a build
# error, 3 clang / libFuzzer missing (SKIPPED, see tools/ensure-fuzz-deps.sh).
set -eu
cd "$(dirname "$0")/.."
ROOT=$(pwd)
FUZZ_SECONDS=${FUZZ_SECONDS:-600}
FUZZ_JOBS=${FUZZ_JOBS:-1}
FUZZ_REPLAY=${FUZZ_REPLAY:-1}
FUZZ_BUILD=${FUZZ_BUILD:-build-fuzz}
JOBS=${JOBS:-2}
PYTHON=${PYTHON:-.venv/bin/python}
HARNESSES=${*:-"fuzz_decoders fuzz_firmware"}
[ "$FUZZ_JOBS" -gt 2 ] && FUZZ_JOBS=2  # the machine is shared: at most 2 processes

if ! tools/ensure-fuzz-deps.sh; then
  echo "FUZZ SKIPPED: clang++ with libFuzzer missing (tools/ensure-fuzz-deps.sh as root installs it)"
  exit 3
fi

# --- build -------------------------------------------------------------------------------
EIGEN_PREFIX=$("$PYTHON" -c "import sysconfig; print(sysconfig.get_paths()['purelib'] + '/cmeel.prefix')")
if [ ! -f "$FUZZ_BUILD/CMakeCache.txt" ]; then
  GEN=""
  command -v ninja >/dev/null 2>&1 && GEN="-G Ninja"
  # shellcheck disable=SC2086 # GEN is empty or two words
  cmake -S tests/fuzz -B "$FUZZ_BUILD" $GEN -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_PREFIX_PATH="$EIGEN_PREFIX" >/dev/null || exit 2
fi
t0=$(date +%s)
cmake --build "$FUZZ_BUILD" -j "$JOBS" >"$FUZZ_BUILD/build.log" 2>&1 || { cat "$FUZZ_BUILD/build.log"; exit 2; }
echo "fuzz build: $(( $(date +%s) - t0 )) s ($FUZZ_BUILD/bin)"

status=0
mkdir -p "$FUZZ_BUILD/logs" "$FUZZ_BUILD/artifacts"

crash_paths() {  # the inputs libFuzzer saved, from its log
  sed -n 's/.*Test unit written to \(.*\)$/\1/p' "$1"
}

for h in $HARNESSES; do
  bin="$FUZZ_BUILD/bin/$h"
  src="tests/fuzz/corpus/$h"
  [ -x "$bin" ] || { echo "$h: no such harness ($bin)"; exit 2; }
  case $h in
    fuzz_firmware) max_len=4096 ;;
    *) max_len=4096 ;;
  esac

  # --- replay: every checked-in seed and regression input, once ---------------------------
  files=""
  [ "$FUZZ_REPLAY" = 0 ] || files=$(find "$src/seeds" "$src/regressions" -type f 2>/dev/null | sort)
  if [ -n "$files" ]; then
    log="$FUZZ_BUILD/logs/$h.replay.log"
    n=$(echo "$files" | wc -l)
    # shellcheck disable=SC2086 # one argument per file (names have no spaces)
    if "$bin" -rss_limit_mb=2048 -timeout=20 $files >"$log" 2>&1; then
      echo "$h: replayed $n corpus files clean"
    else
      # libFuzzer stops at the first failing file: replay each to name them all.
      for f in $files; do
        if ! "$bin" -rss_limit_mb=2048 -timeout=20 "$f" >"$log.one" 2>&1; then
          echo "$h: REGRESSION FAILS: $f"
          grep -m1 -E "INVARIANT FAILED|ERROR: (AddressSanitizer|UndefinedBehaviorSanitizer|libFuzzer)|runtime error" "$log.one" | sed 's/^/    /'
          status=1
        fi
      done
      rm -f "$log.one"
    fi
  fi

  # --- fuzz ------------------------------------------------------------------------------
  [ "$FUZZ_SECONDS" -gt 0 ] || continue
  corpus="$FUZZ_BUILD/corpus/$h"
  artifacts="$FUZZ_BUILD/artifacts/$h/"
  mkdir -p "$corpus" "$artifacts"
  [ -d "$src/seeds" ] && cp -n "$src/seeds/"* "$corpus/" 2>/dev/null || true
  log="$FUZZ_BUILD/logs/$h.log"
  par=""
  [ "$FUZZ_JOBS" -gt 1 ] && par="-fork=$FUZZ_JOBS"
  echo "$h: fuzzing for $FUZZ_SECONDS s (corpus $corpus, log $log)"
  set +e
  # shellcheck disable=SC2086 # par is empty or one word
  "$bin" -max_total_time="$FUZZ_SECONDS" -print_final_stats=1 -max_len=$max_len -timeout=30 \
    -rss_limit_mb=2048 -artifact_prefix="$artifacts" $par "$corpus" >"$log" 2>&1
  rc=$?
  set -e
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  last=$(grep -E '^#[0-9]+.*cov: ' "$log" | tail -1)
  cov=$(echo "$last" | sed -n 's/.*cov: \([0-9]*\).*/\1/p')
  ft=$(echo "$last" | sed -n 's/.*ft: \([0-9]*\).*/\1/p')
  units=$(find "$corpus" -type f | wc -l)
  [ -z "$execs" ] && execs=$(echo "$last" | sed -n 's/^#\([0-9]*\).*/\1/p')
  [ -z "$rate" ] && rate=$(echo "$last" | sed -n 's/.*exec\/s:* \([0-9]*\).*/\1/p')
  echo "$h: ${execs:-?} execs, ${rate:-?} execs/s, cov: ${cov:-?} ft: ${ft:-?}, corpus $units files"
  if [ "${FUZZ_MERGE:-0}" = 1 ] && [ $rc -eq 0 ]; then
    rm -rf "$corpus.merged" && mkdir -p "$corpus.merged"
    if "$bin" -merge=1 -max_len=$max_len -timeout=30 "$corpus.merged" "$corpus" >"$log.merge" 2>&1; then
      rm -rf "$corpus" && mv "$corpus.merged" "$corpus"
      echo "$h: corpus merged to $(find "$corpus" -type f | wc -l) files"
    fi
  fi
  if [ $rc -ne 0 ]; then
    status=1
    echo "$h: FAILED (libFuzzer exit $rc)"
    grep -m3 -E "INVARIANT FAILED|ERROR: (AddressSanitizer|UndefinedBehaviorSanitizer|libFuzzer)|runtime error|SUMMARY" "$log" | sed 's/^/    /'
    for p in $(crash_paths "$log"); do
      echo "$h: CRASH INPUT: $p"
      echo "    replay: $bin $p   (FUZZ_TRACE=1 prints the firmware's replies)"
    done
    echo "    full log: $log"
  fi
done
[ $status -eq 0 ] && echo "fuzz: clean"
exit $status
