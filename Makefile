# The commands developers and CI share. `make test` and `make lint` install what they need.
PYTHON ?= python3
PIP := $(PYTHON) -m pip
STAMP := .make/installed
SOURCES := $(shell find src python -type f \( -name '*.rs' -o -name '*.py' -o -name '*.pyi' -o -name '*.json' \) 2>/dev/null) Cargo.toml pyproject.toml

.PHONY: install lint test test-rust test-python bench demo clean

# Build the extension in release mode and install the package with its test tools.
install: $(STAMP)
$(STAMP): $(SOURCES)
	$(PIP) install --quiet ".[test]"
	@mkdir -p .make && touch $(STAMP)

lint: $(STAMP)
	cargo fmt --check
	cargo clippy --all-targets --all-features -- -D warnings
	$(PYTHON) -m ruff check python tests
	$(PYTHON) -m ruff format --check python tests
	$(PYTHON) -m mypy.stubtest safegap._core

test-rust:
	cargo test --quiet

test-python: $(STAMP)
	$(PYTHON) -m pytest -q

test: test-rust test-python

bench:
	cargo bench

# The main job: the paper's delay figures, and the stability scenario in SUMO under IDC and the
# baselines, each with its table, summary and figure, under results/.
demo: $(STAMP)
	$(PYTHON) -m safegap.cli figures delay --out results/figures
	for c in idc idc-no-prediction scdc vcdc sumo-cacc plexe-ploeg; do \
		$(PYTHON) -m safegap.cli run straight --controller $$c --plot --no-progress --out results/straight || exit 1; \
	done
	$(PYTHON) -m safegap.cli run urgent-brake --controller idc --plot --no-progress --out results/urgent-brake
	$(PYTHON) -m safegap.cli run urgent-brake --controller scdc --plot --no-progress --out results/urgent-brake

clean:
	rm -rf .make target
