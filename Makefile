# The two entry points a newcomer needs: `make demo` and `make test`. Both install what they need.
BUILD ?= build
JOBS ?= $(shell nproc)

.PHONY: deps build demo test sanitize fuzz format clean

deps:
	@scripts/install-deps

$(BUILD)/build.ninja:
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release

build: deps $(BUILD)/build.ninja
	cmake --build $(BUILD) -j $(JOBS)

demo: build
	scripts/demo $(BUILD)/lightbake

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

# One clang build serves both the sanitizers and the fuzzers: ASan + UBSan (every report fatal),
# -O1 with line tables only (the fastest build that still names file:line in a report), the
# third-party parsers compiled in from their headers, libFuzzer coverage on the loaders.
SANITIZE_BUILD ?= build-sanitize
FUZZ_SECONDS ?= 60
FUZZ_JOBS ?= 2

$(SANITIZE_BUILD)/build.ninja:
	cmake -S . -B $(SANITIZE_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
	  -DLIGHTBAKE_FUZZ=ON

# The whole suite (and the fuzz regressions) under the sanitizers, halting on the first report;
# the installed-package test too (the package exports the sanitizers' link options).
sanitize: deps $(SANITIZE_BUILD)/build.ninja
	cmake --build $(SANITIZE_BUILD) -j $(JOBS)
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  ctest --test-dir $(SANITIZE_BUILD) --output-on-failure -j $(JOBS)

# Each libFuzzer target for FUZZ_SECONDS, FUZZ_JOBS at a time; fails on any finding and prints
# its reproducer (under $(SANITIZE_BUILD)/fuzz/artifacts/). FUZZ_KNOWN_OOMS="image": targets whose
# out-of-memory findings are known and open, reported without failing.
fuzz: deps $(SANITIZE_BUILD)/build.ninja
	cmake --build $(SANITIZE_BUILD) -j $(JOBS) --target fuzz_gltf fuzz_glb fuzz_obj fuzz_hdr \
	  fuzz_image fuzz_seeds
	FUZZ_KNOWN_OOMS="$(FUZZ_KNOWN_OOMS)" fuzz/run.sh $(SANITIZE_BUILD) $(FUZZ_SECONDS) $(FUZZ_JOBS)

format:
	clang-format -i $$(git ls-files '*.cpp' '*.h')

clean:
	rm -rf $(BUILD) $(SANITIZE_BUILD) out
