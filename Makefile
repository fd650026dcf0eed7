# Top-level entry points. `make demo` and `make test` work on a fresh Debian 12 machine as root:
# they install the missing Debian packages, configure, build and run.
BUILD_DIR ?= build
ASAN_DIR ?= build-asan
JOBS ?= $(shell nproc)
OUT ?= out/demo
CMAKE_ARGS ?=
# ccache keys on relative paths below the checkout, so clones in other folders (CI) share its cache.
export CCACHE_BASEDIR := $(CURDIR)

.PHONY: all deps configure build test test-asan demo bench clean

all: build

deps:
	@./scripts/install-deps.sh

$(BUILD_DIR)/build.ninja:
	cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)

configure: deps $(BUILD_DIR)/build.ninja

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

# The same tests under AddressSanitizer + UndefinedBehaviorSanitizer (no benchmarks), except those
# labelled `heavy` (legtrack_add_test LABEL): the end-to-end cube calibration renders and detects 200
# images at 1280x1024, about a minute in Release and several times that under the sanitizers; `make
# test` runs it. Run it sanitized on its own with `cd $(ASAN_DIR) && ctest -L heavy`. Also left out
# (ASAN_EXCLUDE, a ctest -E regex over single test cases of executables that are otherwise quick):
# the tier (a) free-lumbar comparison, 10 s in Release and 220 s sanitized (30 IK runs with the
# joint fits); its code paths stay sanitized through ConvertReal.FreeLumbarCoordinatesAreWrittenToTheMot
# and the osim_test free-lumbar Jacobian checks.
ASAN_EXCLUDE ?= ^ConvertReal\.TierAWithAFreeLumbar$$
test-asan: deps
	cmake -S . -B $(ASAN_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release -DLEGTRACK_SANITIZE=ON -DLEGTRACK_BUILD_BENCH=OFF
	cmake --build $(ASAN_DIR) -j $(JOBS)
	cd $(ASAN_DIR) && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --output-on-failure -j $(JOBS) -LE heavy -E '$(ASAN_EXCLUDE)'

demo: build
	./scripts/demo.sh $(BUILD_DIR)/bin $(OUT)

bench: build
	./scripts/bench.sh $(BUILD_DIR)/bin

clean:
	rm -rf $(BUILD_DIR) $(ASAN_DIR)
