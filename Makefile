# spanfx: the one entry point. `make demo` and `make test` do all the set-up themselves.
CC      ?= cc
PYTHON  ?= python3
# Loops aligned to 32 bytes: the span loops are a few instructions long, and where one happens to
# cross a fetch boundary it runs up to a quarter slower, which would swamp comparisons of builds.
OPT     ?= -O3 -falign-loops=32
WARN     = -std=c11 -Wall -Wextra -Wshadow -Wconversion -Werror
CFLAGS  ?=
ALL_CFLAGS = $(WARN) $(OPT) -fPIC $(CFLAGS)
VENV     = .venv
VPY      = $(VENV)/bin/python

# Compiles run on every core (the objects and programs are independent); the tests still run
# one program at a time.
MAKEFLAGS += -j$(shell nproc 2>/dev/null || echo 2)

MODEL_SRC = $(wildcard rtl_model/*.c)
LIB_SRC   = $(MODEL_SRC) $(wildcard csrc/*.c)
SIM_SRC   = $(wildcard csrc/sim/*.c)
HEADERS   = $(wildcard rtl_model/*.h rtl_model/*.inc csrc/*.h csrc/sim/*.h)
C_TESTS   = $(patsubst tests/c/%.c,build/%,$(wildcard tests/c/test_*.c))

.PHONY: bench-tools all lib ctest test demo venv tools vectors sanitize fuzz clean bench soak mutate rtl-test

all: lib

lib: build/libspanfx.so build/spanfx-sim

# The model is compiled once, a file at a time (each stage loop in three versions, see
# SPANFX_VECTORISED in rtl_model/fixed.h, which makes compiling slow); the library, the vector
# replayer and the C tests link the same objects.
LIB_OBJ = $(patsubst %.c,build/obj/%.o,$(LIB_SRC))

build/obj/%.o: %.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -c -o $@ $<

build/libspanfx.so: $(LIB_OBJ)
	$(CC) $(ALL_CFLAGS) -shared -o $@ $(LIB_OBJ) -lm -pthread

# The same model with the counters compiled out (rtl_model/counters.h), for the benchmark's
# cost-of-counting figures and the test that it draws the same images.
NOCOUNT_OBJ = $(patsubst %.c,build/obj_nocount/%.o,$(LIB_SRC))

build/obj_nocount/%.o: %.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -DSPANFX_NO_COUNTERS -c -o $@ $<

build/libspanfx_nocount.so: $(NOCOUNT_OBJ)
	$(CC) $(ALL_CFLAGS) -shared -o $@ $(NOCOUNT_OBJ) -lm -pthread

# The model as `make CFLAGS=-march=native` builds it (one version of the stage loops, compiled
# and tuned for this machine: SPANFX_VECTORISED in rtl_model/fixed.h): the benchmark's comparison
# with the per-level versions of the default build (the images are the same under any flags:
# tests/test_bitexact.py).
build/libspanfx_native.so: $(LIB_SRC) $(HEADERS)
	@mkdir -p build
	$(CC) $(WARN) -O3 -falign-loops=32 -march=native -fPIC $(CFLAGS) -shared -o $@ $(LIB_SRC) -lm -pthread

# The model with only the baseline version of the stage loops (-DSPANFX_PORTABLE, no per-level
# versions): the benchmark's figure of what the vector versions give.
build/libspanfx_portable.so: $(LIB_SRC) $(HEADERS)
	@mkdir -p build
	$(CC) $(ALL_CFLAGS) -DSPANFX_PORTABLE -shared -o $@ $(LIB_SRC) -lm -pthread

# The Phong stage units alone, with counters and without, for the benchmark (bench/stages.c).
build/bench_stages: bench/stages.c $(LIB_OBJ) $(HEADERS)
	$(CC) $(ALL_CFLAGS) -Irtl_model -o $@ $< $(LIB_OBJ) -lm -pthread

build/bench_stages_nocount: bench/stages.c $(NOCOUNT_OBJ) $(HEADERS)
	$(CC) $(ALL_CFLAGS) -DSPANFX_NO_COUNTERS -Irtl_model -o $@ $< $(NOCOUNT_OBJ) -lm -pthread

build/spanfx-sim: $(SIM_SRC) $(LIB_OBJ) $(HEADERS)
	$(CC) $(ALL_CFLAGS) -o $@ $(SIM_SRC) $(LIB_OBJ) -lm -pthread

build/test_%: tests/c/test_%.c $(LIB_OBJ) $(HEADERS) $(wildcard tests/c/*.h)
	$(CC) $(ALL_CFLAGS) -o $@ $< $(LIB_OBJ) -lm -pthread

ctest: $(C_TESTS)
	@for t in $(C_TESTS); do ./$$t || exit 1; done

# The virtual environment: pinned dependencies, then the harness itself (editable; the native
# library comes from build/, so the package's own C build is skipped here).
venv: $(VENV)/.stamp

$(VENV)/.stamp: requirements.txt pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --upgrade pip
	$(VPY) -m pip install --quiet -r requirements.txt
	@# setuptools explains editable installs at length on every one: its notices are not ours to show
	SPANFX_SKIP_NATIVE=1 PYTHONWARNINGS=ignore $(VPY) -m pip install --quiet --no-deps --no-build-isolation -e .
	@touch $@

# Tools the tests run: Icarus Verilog for the RTL of every unit (rtl_model/verilog, under cocotb),
# Verilator and a C++ compiler for its compiled harness, Yosys for synthesis, clang for the
# cross-compiler bit-exactness test and the fuzzer.
tools:
	@missing=""; command -v iverilog >/dev/null 2>&1 || missing="iverilog"; \
	command -v verilator >/dev/null 2>&1 || missing="$$missing verilator"; \
	command -v yosys >/dev/null 2>&1 || missing="$$missing yosys"; \
	command -v clang >/dev/null 2>&1 || missing="$$missing clang"; \
	command -v g++ >/dev/null 2>&1 || missing="$$missing g++"; \
	command -v chromium >/dev/null 2>&1 || missing="$$missing chromium"; \
	if [ -n "$$missing" ]; then \
	  echo "installing$$missing (Debian packages)"; \
	  (apt-get update -qq && apt-get install -y -qq $$missing >/dev/null) || \
	  { echo "error: the tests need the Debian packages:$$missing" >&2; exit 1; }; fi

# The C tests, every golden vector set and the stability catalogue under AddressSanitizer and
# UndefinedBehaviorSanitizer; any report stops the run.
SAN_FLAGS = -std=c11 -Wall -Wextra -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
SAN_OBJ   = $(patsubst %.c,build/san/obj/%.o,$(LIB_SRC))
SAN_TESTS = $(patsubst tests/c/%.c,build/san/%,$(wildcard tests/c/test_*.c))

build/san/obj/%.o: %.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(SAN_FLAGS) -fPIC -c -o $@ $<

build/san/test_%: tests/c/test_%.c $(SAN_OBJ) $(HEADERS) $(wildcard tests/c/*.h)
	$(CC) $(SAN_FLAGS) -o $@ $< $(SAN_OBJ) -lm -pthread

build/san/spanfx-sim: $(SIM_SRC) $(SAN_OBJ) $(HEADERS)
	$(CC) $(SAN_FLAGS) -o $@ $(SIM_SRC) $(SAN_OBJ) -lm -pthread

build/san/libspanfx.so: $(SAN_OBJ)
	$(CC) $(SAN_FLAGS) -shared -o $@ $(SAN_OBJ) -lm -pthread

# The threaded renderer's test under ThreadSanitizer as well: it draws frames on one to four
# threads (tests/c/test_threads_render.c). TSan cannot be loaded into Python.
TSAN_FLAGS = -std=c11 -Wall -Wextra -O1 -g -fno-omit-frame-pointer -fsanitize=thread
TSAN_OBJ   = $(patsubst %.c,build/tsan/obj/%.o,$(LIB_SRC))

build/tsan/obj/%.o: %.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(TSAN_FLAGS) -c -o $@ $<

build/tsan/test_threads_render: tests/c/test_threads_render.c $(TSAN_OBJ) $(HEADERS) $(wildcard tests/c/*.h)
	$(CC) $(TSAN_FLAGS) -o $@ $< $(TSAN_OBJ) -lm -pthread

sanitize: venv $(SAN_TESTS) build/san/spanfx-sim build/san/libspanfx.so build/tsan/test_threads_render
	@for t in $(SAN_TESTS); do ./$$t || exit 1; done
	TSAN_OPTIONS=halt_on_error=1:exitcode=66:die_after_fork=0 ./build/tsan/test_threads_render
	@for d in vectors/*/; do ./build/san/spanfx-sim $$d || exit 1; done
	SPANFX_LIB=build/san/libspanfx.so LD_PRELOAD=$$($(CC) -print-file-name=libasan.so) \
	  ASAN_OPTIONS=detect_leaks=0 $(VPY) -m pyharness stability --out build/san/stability

# libFuzzer over the readers of vector input (manifest JSON, hex records), from the committed
# seed corpus, for FUZZ_SECONDS.
FUZZ_SECONDS ?= 60
fuzz: tools
	@mkdir -p build/fuzz-corpus
	clang -std=c11 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
	  -o build/fuzz_vectors tests/fuzz/fuzz_vectors.c csrc/sim/json.c $(LIB_SRC) -lm -pthread
	./build/fuzz_vectors -max_total_time=$(FUZZ_SECONDS) -print_final_stats=1 build/fuzz-corpus tests/fuzz/corpus

# The randomized corpus of frames against the no-silent-error invariant (pyharness/corpus.py), for
# SOAK_SECONDS from seed SOAK_SEED: prints cases per second and every failing seed.
SOAK_SECONDS ?= 600
SOAK_SEED ?= 0
soak: venv lib
	$(VPY) -m pyharness.corpus --seconds $(SOAK_SECONDS) --seed $(SOAK_SEED)

# Mutation testing: every mutant of tests/mutate/mutants.toml (the model's units, the reference,
# the harness) must make the suite fail; prints the kill table. MUTATE_ARGS="--only shader".
mutate: venv lib build/libspanfx_nocount.so
	$(VPY) tests/mutate/run.py $(MUTATE_ARGS)

# Every RTL unit on every committed golden set (or VEC=DIR, a set of your own; UNIT=normalise one
# unit; DUT=my.v a module of your own in its place, same name and ports; WAVES=1 dumps FST into
# build/rtl/SET/UNIT/), checked record by record under Icarus Verilog and cocotb.
rtl-test: venv tools
	$(VPY) -m pyharness.rtl test $(if $(VEC),--vec $(VEC)) $(if $(UNIT),--unit $(UNIT)) $(if $(DUT),--dut $(DUT)) \
	  $(if $(WAVES),--waves) $(if $(SIM),--sim $(SIM))

# Rewrite the committed golden vectors (vectors/golden.toml) after an intended model change.
vectors: venv lib
	$(VENV)/bin/spanfx vectors --golden

# Throughput, scaling, the fixed-point Python peer and a 1,000-row sweep: bench/results.{json,md}.
# The benchmark's peer: Mesa llvmpipe (Debian packages) through moderngl (bench/requirements.txt)
bench-tools: venv
	@missing=""; for p in libegl1 libegl-mesa0 libgl1-mesa-dri; do \
	  dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing$$missing (Debian packages)"; \
	  (apt-get update -qq && apt-get install -y -qq $$missing >/dev/null) || \
	  { echo "error: the benchmark's peer needs the Debian packages:$$missing" >&2; exit 1; }; fi
	$(VPY) -m pip install --quiet -r bench/requirements.txt

bench: venv bench-tools lib build/libspanfx_nocount.so build/libspanfx_native.so build/libspanfx_portable.so build/bench_stages \
       build/bench_stages_nocount
	$(VPY) bench/bench.py

demo: venv lib
	$(VENV)/bin/spanfx render teapot --out out/demo

test: venv lib build/libspanfx_nocount.so tools ctest
	$(VPY) -m pytest -q tests

clean:
	rm -rf build out pyharness/*.so
