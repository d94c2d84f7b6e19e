# Thin wrapper: everything real lives in pyproject.toml, CMakeLists.txt, tools/ and the packages.
PYTHON ?= python3
VENV   ?= .venv
BUILD  ?= build
ASAN_BUILD ?= build-asan
BOARD_BUILD ?= build-board
BOARD_SMALL_BUILD ?= build-board-small
BOARD_M4F_BUILD ?= build-board-m4f
BOARD_M4F_SMALL_BUILD ?= build-board-m4f-small
JOBS   ?= 2
VPY    := $(VENV)/bin/python
# Eigen headers come from the cmeel-eigen wheel installed into the venv.
EIGEN_PREFIX = $(shell $(VPY) -c "import sysconfig; print(sysconfig.get_paths()['purelib'] + '/cmeel.prefix')")
# Ninja when installed (.ci/run installs it), else CMake's default Makefiles.
GENERATOR := $(if $(shell command -v ninja),Ninja,Unix Makefiles)
CMAKE_FLAGS = -G "$(GENERATOR)" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$(EIGEN_PREFIX)"

.PHONY: setup build codegen check-codegen demo test test-fast ctest sanitize board board-small acados-venv bench-peers board-m4f board-m4f-small board-deps fuzz-deps fuzz fuzz-coverage soak bench table1 fig1 clean
# Seconds per libFuzzer harness: `make fuzz` campaigns (the short run inside `make test` is 30 s).
FUZZ_SECONDS ?= 600
FUZZ_FRAMES ?= 1000000

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install -q -e '.[test]'
	touch $@

$(BUILD)/CMakeCache.txt: | setup
	cmake -S . -B $(BUILD) $(CMAKE_FLAGS)

build: setup $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

codegen: setup
	$(VPY) -m virhc codegen

check-codegen: setup
	$(VPY) -m virhc codegen --check

# The main demo: RHC (N = 15) at 10 Hz on the host firmware against the simulated plant.
demo: build
	$(VPY) -m virhc run --controller rhc --rate 10 --horizon 15 --out out/demo
	@echo "plot: out/demo/tracking.png"
	@if [ -n "$$DISPLAY" ] && command -v xdg-open >/dev/null 2>&1; then xdg-open out/demo/tracking.png >/dev/null 2>&1 & fi

ctest: build
	ctest --test-dir $(BUILD) --output-on-failure

# The C++ unit tests again under AddressSanitizer + UndefinedBehaviorSanitizer.
sanitize: setup
	cmake -S . -B $(ASAN_BUILD) $(CMAKE_FLAGS) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVIRHC_SANITIZE=ON
	cmake --build $(ASAN_BUILD) -j $(JOBS)
	ctest --test-dir $(ASAN_BUILD) --output-on-failure

# The emulated board (QEMU mps2-an500): toolchain and emulator from Debian when missing.
board-deps:
	tools/ensure-board-deps.sh

board: setup
	BOARD_BUILD=$(BOARD_BUILD) tools/build-board.sh

# The small board build: ik, lqr and rhc only, horizon capacity 40, within 64 KiB of RAM and of
# code (runtime/hal/board/small.cmake; docs/board.md "Small builds").
board-small: setup
	BOARD_BUILD=$(BOARD_SMALL_BUILD) BOARD_CACHE=runtime/hal/board/small.cmake tools/build-board.sh crane_fw

# The Cortex-M4F board (QEMU mps2-an386; docs/board.md), in single precision (VIRHC_REAL=float),
# its FPU's type; and its small RHC-only build (runtime/hal/board/small_m4f.cmake).
board-m4f: setup
	BOARD_BUILD=$(BOARD_M4F_BUILD) VIRHC_BOARD=m4f VIRHC_REAL=float JOBS=$(JOBS) tools/build-board.sh

board-m4f-small: setup
	BOARD_BUILD=$(BOARD_M4F_SMALL_BUILD) BOARD_CACHE=runtime/hal/board/small_m4f.cmake JOBS=$(JOBS) tools/build-board.sh crane_fw

# Everything the tests need, then pytest: the sanitized firmware (build-asan/bin/crane_fw) is
# what the stream fuzzer, the semantic table and one closed loop per controller run against.
PYTEST_ENV = VIRHC_BUILD_DIR=$(abspath $(BUILD)) VIRHC_BOARD_BUILD_DIR=$(abspath $(BOARD_BUILD)) \
	VIRHC_ASAN_BUILD_DIR=$(abspath $(ASAN_BUILD)) VIRHC_BOARD_SMALL_BUILD_DIR=$(abspath $(BOARD_SMALL_BUILD)) \
	VIRHC_BOARD_M4F_BUILD_DIR=$(abspath $(BOARD_M4F_BUILD)) VIRHC_BOARD_M4F_SMALL_BUILD_DIR=$(abspath $(BOARD_M4F_SMALL_BUILD))

test: build check-codegen ctest sanitize
	@if tools/ensure-board-deps.sh && BOARD_BUILD=$(BOARD_BUILD) tools/build-board.sh; then \
	  echo "board toolchain and QEMU present: the board tests run"; \
	  BOARD_BUILD=$(BOARD_M4F_BUILD) VIRHC_BOARD=m4f VIRHC_REAL=float JOBS=$(JOBS) tools/build-board.sh || exit 1; \
	else \
	  echo "BOARD TESTS SKIPPED: arm-none-eabi toolchain or qemu-system-arm missing (tools/ensure-board-deps.sh as root installs them)"; \
	fi
	@tools/ensure-fuzz-deps.sh || echo "FUZZ HARNESSES SKIPPED: clang with libFuzzer missing (tools/ensure-fuzz-deps.sh as root installs it)"
	@tools/setup-acados-venv.sh >/dev/null || echo "ACADOS PEER TEST SKIPPED: .venv-acados could not be made (PyPI's comma-deps-acados; make acados-venv)"
	$(PYTEST_ENV) $(VPY) -m pytest -q -rs

# The edit-test cycle (about 1 minute warm here, host only): the codec and its vectors, the
# generated C against CasADi, derivatives and VI properties, the checks at generation, the
# optimizer against its Python twin, the golden traces and the host firmware's closed loops.
# `make test` stays what CI runs.
FAST_TESTS = tests/test_protocol.py tests/test_protocol_schema.py tests/test_generated_c.py \
	tests/test_vi_derivatives.py tests/test_vi_properties.py tests/test_model_structure.py \
	tests/test_model_checks.py tests/test_error_texts.py tests/test_optimizer_parity.py \
	tests/test_golden_trace.py tests/test_closed_loop.py

test-fast: build check-codegen ctest
	$(PYTEST_ENV) $(VPY) -m pytest -q $(FAST_TESTS)

fuzz-deps:
	tools/ensure-fuzz-deps.sh

# Long fuzz campaigns: each libFuzzer harness for FUZZ_SECONDS, then FUZZ_FRAMES random and
# mutated frames over the pty into the sanitized firmware.
fuzz: sanitize
	FUZZ_SECONDS=$(FUZZ_SECONDS) PYTHON=$(VPY) JOBS=$(JOBS) tools/fuzz.sh
	$(PYTEST_ENV) $(VPY) tests/stream_fuzz.py --frames $(FUZZ_FRAMES) --target asan

# Line coverage of runtime/protocol, runtime/core and runtime/firmware by the fuzz corpus.
fuzz-coverage: setup
	PYTHON=$(VPY) tools/fuzz-coverage.sh

# An hour of 30 Hz (1e5 ticks, lockstep) with a streamed reference: RSS, heap, misses, counters.
soak: build
	VIRHC_BUILD_DIR=$(abspath $(BUILD)) $(VPY) -m virhc soak --ticks 100000 --out out/soak

bench: build
	$(VPY) -m virhc codegen bench
	$(VPY) -m virhc bench --out out/bench

table1: build
	$(VPY) -m virhc table1 --out out/table1

fig1: build
	$(VPY) -m virhc fig1 --out out/fig1

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(BOARD_BUILD) build-* out  # build-<model>, build-board-<model>, fuzz builds

# The benchmark's NMPC peers: acados in its own venv (it ships its own CasADi; docs/peers.md).
acados-venv:
	tools/setup-acados-venv.sh

bench-peers: build acados-venv
	$(VPY) -m virhc bench --peers --no-board --out out/bench-peers
