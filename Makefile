# Thin wrapper: everything real lives in pyproject.toml, CMakeLists.txt, tools/ and the packages.
PYTHON ?= python3
VENV   ?= .venv
BUILD  ?= build
ASAN_BUILD ?= build-asan
BOARD_BUILD ?= build-board
JOBS   ?= 2
VPY    := $(VENV)/bin/python
# Eigen headers come from the cmeel-eigen wheel installed into the venv.
EIGEN_PREFIX = $(shell $(VPY) -c "import sysconfig; print(sysconfig.get_paths()['purelib'] + '/cmeel.prefix')")
# Ninja when installed (.ci/run installs it), else CMake's default Makefiles.
GENERATOR := $(if $(shell command -v ninja),Ninja,Unix Makefiles)
CMAKE_FLAGS = -G "$(GENERATOR)" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$(EIGEN_PREFIX)"

.PHONY: setup build codegen check-codegen demo test ctest sanitize board board-deps bench table1 fig1 clean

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
	$(VPY) -m codegen

check-codegen: setup
	$(VPY) -m codegen --check

# The main demo: RHC (N = 15) at 10 Hz on the host firmware against the simulated plant.
demo: build
	$(VPY) -m host run --controller rhc --rate 10 --horizon 15 --out out/demo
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

test: build check-codegen ctest sanitize
	@if tools/ensure-board-deps.sh && BOARD_BUILD=$(BOARD_BUILD) tools/build-board.sh; then \
	  echo "board toolchain and QEMU present: the board tests run"; \
	else \
	  echo "BOARD TESTS SKIPPED: arm-none-eabi toolchain or qemu-system-arm missing (tools/ensure-board-deps.sh as root installs them)"; \
	fi
	VIRHC_BUILD_DIR=$(abspath $(BUILD)) VIRHC_BOARD_BUILD_DIR=$(abspath $(BOARD_BUILD)) $(VPY) -m pytest -q -rs

bench: build
	$(VPY) -m codegen bench
	$(VPY) -m host bench --out out/bench

table1: build
	$(VPY) -m host table1 --out out/table1

fig1: build
	$(VPY) -m host fig1 --out out/fig1

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(BOARD_BUILD) out
