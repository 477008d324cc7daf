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
	RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --lib --all-features --quiet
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

# The main job: the paper's evaluation reproduced in SUMO (quick version, ≈ 3 min on 2 cores once
# installed, most of it the bottleneck sweep): delay figures, stability, prediction, distances,
# urgent brake, capacity, safety, bottleneck flows, report.md.
demo: $(STAMP)
	$(PYTHON) -m safegap reproduce --quick --out results

clean:
	rm -rf .make target
