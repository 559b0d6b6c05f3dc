# spanfx: the one entry point. `make demo` and `make test` do all the set-up themselves.
CC      ?= cc
PYTHON  ?= python3
OPT     ?= -O2
WARN     = -std=c11 -Wall -Wextra -Wshadow -Wconversion -Werror
CFLAGS  ?=
ALL_CFLAGS = $(WARN) $(OPT) -fPIC $(CFLAGS)
VENV     = .venv
VPY      = $(VENV)/bin/python

MODEL_SRC = $(wildcard rtl_model/*.c)
LIB_SRC   = $(MODEL_SRC) $(wildcard csrc/*.c)
SIM_SRC   = $(wildcard csrc/sim/*.c)
HEADERS   = $(wildcard rtl_model/*.h csrc/*.h csrc/sim/*.h)
C_TESTS   = $(patsubst tests/c/%.c,build/%,$(wildcard tests/c/test_*.c))

.PHONY: all lib ctest test demo venv tools vectors clean bench

all: lib

lib: build/libspanfx.so build/spanfx-sim

build/libspanfx.so: $(LIB_SRC) $(HEADERS)
	@mkdir -p build
	$(CC) $(ALL_CFLAGS) -shared -o $@ $(LIB_SRC) -lm

build/spanfx-sim: $(SIM_SRC) $(LIB_SRC) $(HEADERS)
	@mkdir -p build
	$(CC) $(ALL_CFLAGS) -o $@ $(SIM_SRC) $(LIB_SRC) -lm

build/test_%: tests/c/test_%.c $(LIB_SRC) $(HEADERS) $(wildcard tests/c/*.h)
	@mkdir -p build
	$(CC) $(ALL_CFLAGS) -o $@ $< $(LIB_SRC) -lm

ctest: $(C_TESTS)
	@for t in $(C_TESTS); do ./$$t || exit 1; done

# The virtual environment: pinned dependencies, then the harness itself (editable; the native
# library comes from build/, so the package's own C build is skipped here).
venv: $(VENV)/.stamp

$(VENV)/.stamp: requirements.txt pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --upgrade pip
	$(VPY) -m pip install --quiet -r requirements.txt
	SPANFX_SKIP_NATIVE=1 $(VPY) -m pip install --quiet --no-deps --no-build-isolation -e .
	@touch $@

# Tools the tests run: Icarus Verilog for the RTL testbench of the golden span vectors.
tools:
	@command -v iverilog >/dev/null 2>&1 || { \
	  echo "installing iverilog (Debian package)"; \
	  (apt-get update -qq && apt-get install -y -qq iverilog >/dev/null) || \
	  { echo "error: iverilog is needed by the tests; install the Debian package iverilog" >&2; exit 1; }; }

# Rewrite the committed golden vectors (vectors/golden.toml) after an intended model change.
vectors: venv lib
	$(VENV)/bin/spanfx vectors --golden

demo: venv lib
	$(VENV)/bin/spanfx render teapot --out out/demo

test: venv lib tools ctest
	$(VPY) -m pytest -q tests

clean:
	rm -rf build out pyharness/*.so
