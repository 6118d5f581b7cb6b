# quadhil: `make demo` flies the paper's flight tests, `make test` runs ruff and pytest.
# Both create .venv and install everything from PyPI on first use.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test lint bench install clean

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

# pytest exits 5 when it collects no test: said loudly, not counted as a failure.
test: $(STAMP)
	@command -v arm-none-eabi-gcc >/dev/null && command -v qemu-system-arm >/dev/null || \
	  echo "make test: no arm toolchain or QEMU (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm): the emulated-board tests are skipped"
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q || { rc=$$?; [ $$rc -eq 5 ] && echo "pytest: no tests collected" || exit $$rc; }

bench: $(STAMP)
	$(BIN)/quadhil bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
