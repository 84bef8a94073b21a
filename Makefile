# ridesweep: the two commands a new user needs are `make run` and `make test`.
#
#   make run      runs the published sine study and prints T_LC per wheel and speed beside
#                 the published values (MODEL.md section 9)
#   make test     what CI runs: format, lints, all tests, Python interop of the Parquet output
#   make bench    work-precision table of the solver and the runner's throughput and memory
#   make profile  where the solver's time goes (instruction counts from callgrind)

CARGO ?= cargo
VENV  ?= .venv
PY    := $(VENV)/bin/python
BIN   := target/release/ridesweep

.PHONY: run test fmt-check lint unit interop bench bench-core bench-runner profile venv clean-results build

build:
	$(CARGO) build --release --bin ridesweep

run: build
	$(BIN) run studies/paper-sine.json --force
	$(BIN) compare results/paper-sine

test: fmt-check lint unit interop

fmt-check:
	$(CARGO) fmt --all -- --check

lint:
	$(CARGO) clippy --workspace --all-targets -- -D warnings

unit:
	$(CARGO) test --workspace

$(PY):
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --disable-pip-version-check pyarrow duckdb polars

venv: $(PY)

# Reads a real result dataset with pyarrow, DuckDB and Polars.
interop: build $(PY)
	rm -rf target/interop
	$(BIN) run studies/asymmetric.json --out target/interop/asymmetric --quiet --rows-per-part 5
	$(PY) tests/interop.py target/interop/asymmetric

bench: bench-core bench-runner

bench-core:
	$(CARGO) bench -p ridesweep-core --bench solver

bench-runner: build
	bash bench/runner.sh

profile:
	$(CARGO) build --release -p ridesweep-core --example profile_sine
	valgrind --tool=callgrind --callgrind-out-file=target/callgrind.out target/release/examples/profile_sine 0.008 5 1
	callgrind_annotate target/callgrind.out | head -40

clean-results:
	rm -rf results/*/
