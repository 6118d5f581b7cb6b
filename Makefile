# quadhil: `make demo` flies the paper's flight tests, `make test` builds the firmware and runs
# its C tests, then ruff and pytest; `make firmware` builds the firmware (firmware/Makefile).
# Both create .venv and install everything from PyPI on first use.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test lint bench install clean firmware firmware-test

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/quadhil demo --out runs

lint: $(STAMP)
	$(BIN)/ruff check .

# The firmware needs a C compiler ($$CC or cc): without one it is said loudly and skipped (its
# pytest tests skip too), never silently.
HAVE_CC = command -v $${CC:-cc} >/dev/null 2>&1
firmware:
	@if $(HAVE_CC); then $(MAKE) -C firmware all; \
	else echo "firmware: no C compiler ($${CC:-cc}): NOT BUILT"; fi

firmware-test:
	@if $(HAVE_CC); then $(MAKE) -C firmware test; \
	else echo "firmware: no C compiler ($${CC:-cc}): C tests SKIPPED"; fi

# pytest exits 5 when it collects no test: said loudly, not counted as a failure.
test: $(STAMP) firmware-test
	@command -v arm-none-eabi-gcc >/dev/null && command -v qemu-system-arm >/dev/null || \
	  echo "make test: no arm toolchain or QEMU (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm): the emulated-board tests are skipped"
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q || { rc=$$?; [ $$rc -eq 5 ] && echo "pytest: no tests collected" || exit $$rc; }

bench: $(STAMP)
	$(BIN)/quadhil bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
	$(MAKE) -C firmware clean
