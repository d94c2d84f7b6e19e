#!/bin/sh
# Configure (once) and build the board tree (arm-none-eabi; QEMU mps2-an500, or mps2-an386
# with VIRHC_BOARD=m4f) into build-board/, then print the firmware ELF paths.
#   tools/build-board.sh [target...]   (default: all targets)
# Environment: BOARD_BUILD (build
# directory, default build-board), JOBS (default 2), VPY (python with cmeel-eigen,
# default .venv/bin/python), VIRHC_MODEL (the model, default crane) and VIRHC_GENERATED_DIR
# (its generated code, default generated_c/), used when the build directory is configured.
# Also passed on when configuring, if set: VIRHC_BOARD (m7, the default, or m4f: the
# Cortex-M4F; give it its own BOARD_BUILD, e.g. build-board-m4f), BOARD_CACHE (a CMake
# initial-cache file, e.g. runtime/hal/board/small.cmake for the small RHC-only build), VIRHC_CONTROLLERS,
# VIRHC_MAX_HORIZON, VIRHC_MAX_REFERENCE_POINTS, VIRHC_MAX_SUBSTEPS, VIRHC_STORE_LINEARIZATION,
# VIRHC_LINK_FOR_SIZE, VIRHC_BOARD_FPU_UL2D, VIRHC_BOARD_STACK_SIZE and VIRHC_REAL (the build options,
# docs/board.md); unset, CMake's defaults.
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"
BUILD=${BOARD_BUILD:-build-board}
JOBS=${JOBS:-2}
VPY=${VPY:-$ROOT/.venv/bin/python}

for tool in cmake arm-none-eabi-gcc; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "build-board.sh: '$tool' not found (run tools/ensure-board-deps.sh as root)" >&2
    exit 3
  fi
done

# A tree is configured once, so another board or precision asked of it would be ignored
# silently and the wrong firmware run; refuse instead.
refuse_other() {  # refuse_other NAME WANTED DEFAULT
  [ -f "$BUILD/CMakeCache.txt" ] && [ -n "$2" ] || return 0
  configured=$(sed -n "s/^$1:[A-Z]*=//p" "$BUILD/CMakeCache.txt")
  if [ "${configured:-$3}" != "$2" ]; then
    echo "build-board.sh: $BUILD is configured for $1=${configured:-$3}, not $2" \
         "(use another BOARD_BUILD, or remove $BUILD)" >&2
    exit 2
  fi
}
refuse_other VIRHC_BOARD "${VIRHC_BOARD:-}" m7
refuse_other VIRHC_REAL "${VIRHC_REAL:-}" double

if [ ! -f "$BUILD/CMakeCache.txt" ]; then
  # Eigen's CMake package from the venv's cmeel-eigen wheel (as the host build uses);
  # without it, find_package falls back to a system Eigen (libeigen3-dev), if any.
  prefix=""
  if [ -x "$VPY" ]; then
    prefix=$("$VPY" -c "import sysconfig; print(sysconfig.get_paths()['purelib'] + '/cmeel.prefix')")
    [ -d "$prefix" ] || prefix=""
  fi
  generator="Unix Makefiles"
  command -v ninja >/dev/null 2>&1 && generator=Ninja
  cmake -S . -B "$BUILD" -G "$generator" \
    ${BOARD_CACHE:+-C "$BOARD_CACHE"} \
    -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi.cmake \
    -DCMAKE_BUILD_TYPE=Release \
    ${prefix:+"-DCMAKE_PREFIX_PATH=$prefix"} \
    ${VIRHC_BOARD:+"-DVIRHC_BOARD=$VIRHC_BOARD"} \
    ${VIRHC_MODEL:+"-DVIRHC_MODEL=$VIRHC_MODEL"} \
    ${VIRHC_GENERATED_DIR:+"-DVIRHC_GENERATED_DIR=$VIRHC_GENERATED_DIR"} \
    ${VIRHC_CONTROLLERS:+"-DVIRHC_CONTROLLERS=$VIRHC_CONTROLLERS"} \
    ${VIRHC_MAX_HORIZON:+"-DVIRHC_MAX_HORIZON=$VIRHC_MAX_HORIZON"} \
    ${VIRHC_MAX_REFERENCE_POINTS:+"-DVIRHC_MAX_REFERENCE_POINTS=$VIRHC_MAX_REFERENCE_POINTS"} \
    ${VIRHC_MAX_SUBSTEPS:+"-DVIRHC_MAX_SUBSTEPS=$VIRHC_MAX_SUBSTEPS"} \
    ${VIRHC_STORE_LINEARIZATION:+"-DVIRHC_STORE_LINEARIZATION=$VIRHC_STORE_LINEARIZATION"} \
    ${VIRHC_LINK_FOR_SIZE:+"-DVIRHC_LINK_FOR_SIZE=$VIRHC_LINK_FOR_SIZE"} \
    ${VIRHC_BOARD_FPU_UL2D:+"-DVIRHC_BOARD_FPU_UL2D=$VIRHC_BOARD_FPU_UL2D"} \
    ${VIRHC_BOARD_STACK_SIZE:+"-DVIRHC_BOARD_STACK_SIZE=$VIRHC_BOARD_STACK_SIZE"} \
    ${VIRHC_REAL:+"-DVIRHC_REAL=$VIRHC_REAL"}
fi
if [ "$#" -gt 0 ]; then
  cmake --build "$BUILD" -j "$JOBS" --target "$@"
else
  cmake --build "$BUILD" -j "$JOBS"
fi

find "$BUILD" -name '*.elf' -not -path '*/CMakeFiles/*' | sort | while read -r elf; do
  echo "board firmware: $(cd "$(dirname "$elf")" && pwd)/$(basename "$elf")"
done
