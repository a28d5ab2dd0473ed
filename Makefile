# Two entry points (README Quickstart): `make demo` and `make test`.
# Both create .venv if it is missing and install the project into it.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
DEMO_OUT ?= demo-output

.PHONY: demo test test-fast lint clean clean-cache gnuradio rtl-tools rtl-test

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: $(VENV)/.installed
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

demo: $(VENV)/.installed
	$(BIN)/rings demo --out $(DEMO_OUT) --force

# GNU Radio 3.10 stands in for a receiver nobody here wrote (tests/recording/test_foreign.py);
# its Python bindings are Debian's, for /usr/bin/python3.  Installed where apt is at hand (root
# on CI); elsewhere its tests skip, saying why.
gnuradio:
	@/usr/bin/python3 -c "import gnuradio" 2>/dev/null || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	      --no-install-recommends gnuradio >/dev/null) || echo "gnuradio: apt-get failed; its tests will skip"; \
	  else echo "gnuradio: not installed (apt-get install gnuradio, as root); its tests will skip"; fi; }

# Icarus Verilog and Yosys (Debian packages iverilog, yosys) for the reference RTL's tests and
# `rings rtl report` (firmware_model/rtl); installed where apt is at hand (root on CI);
# elsewhere those tests skip, saying why.  cocotb comes with the `test` extra.
rtl-tools:
	@command -v iverilog >/dev/null && command -v yosys >/dev/null || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	      --no-install-recommends iverilog yosys >/dev/null) || echo "rtl-tools: apt-get failed; the RTL tests will skip"; \
	  else echo "rtl-tools: not installed (apt-get install iverilog yosys, as root); the RTL tests will skip"; fi; }

# The golden vectors through your own RTL (firmware_model/README.md, "RTL port contract"):
#   make rtl-test RTL="top.v more.v" TOP=my_channel [VECTORS="adc1_bit wideband3"]
# without RTL, the reference RTL (firmware_model/rtl/hdl).
RTL ?=
TOP ?= rings_channel
VECTORS ?=
rtl-test: $(VENV)/.installed-test rtl-tools
	$(BIN)/python -m firmware_model.rtl.tb.run $(foreach f,$(RTL),--rtl $(f)) --top $(TOP) $(VECTORS)

# Two parts: the tests that only compute (their own Dask clusters included), on TEST_WORKERS
# processes (pytest-xdist, one test file per process at a time); then, alone, those whose
# subject is wall-clock behaviour (marker `timing`: real-time streams, kills at a moment,
# a bound on how long something takes), so no other test's load changes what they measure.
TEST_WORKERS ?= auto
test: $(VENV)/.installed-test gnuradio rtl-tools
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m "not timing"
	$(BIN)/python -m pytest -q -m timing

# the suite without the Monte Carlo, paper and Dask tests (markers in pyproject.toml)
test-fast: $(VENV)/.installed-test
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m "not slow and not paper and not dask and not timing"

lint: $(VENV)/.installed-test
	$(BIN)/ruff check .

clean: clean-cache
	rm -rf $(VENV) $(DEMO_OUT) build rtl-build *.egg-info

# numba's on-disk caches (the kernels recompile on their own after any edit of the code
# they depend on: firmware_model/jit.py); this only frees the space
clean-cache:
	find rings_payload firmware_model -name '*.nbi' -delete -o -name '*.nbc' -delete
