# Thin wrapper: everything real lives in pyproject.toml, CMakeLists.txt and the tools.
PYTHON ?= python3
VENV   ?= .venv
BUILD  ?= build
VPY    := $(VENV)/bin/python
# Eigen headers come from the cmeel-eigen wheel installed into the venv.
EIGEN_PREFIX = $(shell $(VPY) -c "import sysconfig; print(sysconfig.get_paths()['purelib'] + '/cmeel.prefix')")
JOBS   ?= 2

.PHONY: setup build codegen check-codegen demo test ctest clean bench

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install -q -e '.[test]'
	touch $@

$(BUILD)/CMakeCache.txt: | setup
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$(EIGEN_PREFIX)"

build: setup $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

codegen: setup
	$(VPY) -m codegen

check-codegen: setup
	$(VPY) -m codegen --check

demo: build
	$(VPY) -m host.demo_vi --build $(BUILD) --out out/demo

ctest: build
	ctest --test-dir $(BUILD) --output-on-failure

test: build check-codegen ctest
	VIRHC_BUILD_DIR=$(abspath $(BUILD)) $(VPY) -m pytest -q

bench: build
	$(VPY) -m codegen bench

clean:
	rm -rf $(BUILD) out
