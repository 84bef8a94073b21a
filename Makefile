# ridesweep: the two commands a new user needs are `make run` and `make test`.
#
#   make run      runs the published sine study and prints T_LC per wheel and speed beside
#                 the published values (MODEL.md section 9)
#   make test     what CI runs: format, lints, all tests, Python interop of the Parquet output,
#                 the time-series dataset in pyarrow/DuckDB/Polars, the report in headless Chromium,
#                 a real one-node Slurm cluster (cluster-test; as root)
#   make bench    work-precision table of the solver, the yardstick (a lean RK4 loop) against
#                 `ridesweep run` end to end on the sine sweep and on ISO 8608 random roads, and
#                 the runner's throughput and memory
#   make profile  where the solver's time goes (instruction counts from callgrind)

CARGO ?= cargo
VENV  ?= .venv
PY    := $(VENV)/bin/python
# `make run` and the tests share one build: the test profile's binary (`cargo test` builds it;
# the solver crate and faer are optimised in it, see Cargo.toml), so a fresh machine compiles
# the dependency tree once. `make release` builds the optimised binary (benchmarks use it).
BIN   := target/debug/ridesweep
TEST_BIN := target/debug/ridesweep
RELEASE_BIN := target/release/ridesweep

.PHONY: run test fmt-check lint unit interop sensitivity-interop reference viz timeseries-interop report-check cluster-test docs-images bench bench-core bench-yardstick bench-runner profile venv clean-results build release

build:
	$(CARGO) build --bin ridesweep

release:
	$(CARGO) build --release --bin ridesweep

run: build
	$(BIN) run studies/paper-sine.json --force
	$(BIN) compare results/paper-sine

test: fmt-check lint unit interop reference timeseries-interop sensitivity-interop report-check cluster-test

fmt-check:
	$(CARGO) fmt --all -- --check

lint:
	$(CARGO) clippy --workspace --all-targets -- -D warnings

unit:
	$(CARGO) test --workspace

# The venv is rebuilt when the pinned requirements change.
# A stamp file records that the venv holds the pinned requirements (the interpreter itself
# is a symlink whose date says nothing).
VENV_STAMP := $(VENV)/.requirements-installed
$(VENV_STAMP): tests/requirements.txt
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r tests/requirements.txt
	touch $(VENV_STAMP)

venv: $(VENV_STAMP)

# Reads a real result dataset with pyarrow, DuckDB and Polars.
interop: $(VENV_STAMP)
	$(CARGO) build --bin ridesweep
	rm -rf target/interop
	$(TEST_BIN) run studies/asymmetric.json --out target/interop/asymmetric --quiet --rows-per-part 5
	$(TEST_BIN) export target/interop/asymmetric --long
	$(PY) tests/interop.py target/interop/asymmetric

# Runs the example Sobol' and Morris studies, analyses them, and checks the indices with SALib.
sensitivity-interop: $(VENV_STAMP)
	$(CARGO) build --bin ridesweep
	rm -rf target/sensitivity
	$(TEST_BIN) run studies/sobol.json --out target/sensitivity/sobol --quiet
	$(TEST_BIN) run studies/morris.json --out target/sensitivity/morris --quiet
	$(TEST_BIN) analyze target/sensitivity/sobol --resamples 200
	$(TEST_BIN) analyze target/sensitivity/morris --resamples 200
	$(PY) tests/sensitivity_salib.py target/sensitivity/sobol target/sensitivity/morris

# The default solver against an independent SciPy reference (solve_ivp events): T_LC, loads,
# strokes, the body's peak acceleration, pitch and roll; on sine and pulse roads, then on
# obstacles, a measured profile, the tyre envelope, contact "always" and another truck.
reference: $(VENV_STAMP)
	$(CARGO) build --bin ridesweep
	$(PY) tests/reference/reference.py $(TEST_BIN) target/reference
	$(PY) tests/reference/obstacles.py $(TEST_BIN) target/reference-obstacles

# A small real result with time series, one injected failure, its plots and its report.
# (`ridesweep run` exits 1 because of the injected failure.)
VIZ := target/viz/asymmetric
viz:
	$(CARGO) build --bin ridesweep
	rm -rf target/viz
	$(TEST_BIN) run studies/asymmetric.json --out $(VIZ) --quiet --rows-per-part 5 \
	    --inject-faults fail:3 --time-series '{"runs": [0, 7, 17], "sample_dt_s": 0.001}'; \
	    test $$? -eq 1
	$(TEST_BIN) report $(VIZ)

# Reads the time-series dataset with pyarrow, DuckDB and Polars; T_LC from s_j vs the summary.
timeseries-interop: viz $(VENV_STAMP)
	$(PY) tests/timeseries_interop.py $(VIZ)

# Renders the report in headless Chromium (Debian's package, installed when missing and root).
report-check: viz
	bash tests/setup/ensure-debian-packages.sh /usr/bin/chromium chromium fonts-dejavu-core
	python3 tests/browser_check.py $(VIZ)/report/index.html --min-images 5 \
	    --screenshot target/viz/report.png

# A one-node Slurm cluster (Debian's slurm-wlm and munge, installed when missing; as root) runs
# the README's array job, then one cancelled mid-way with scancel and resubmitted; each result
# is checked row for row against one unsharded run. Stops the daemons and cleans up at exit.
cluster-test: $(VENV_STAMP)
	$(CARGO) build --bin ridesweep
	RIDESWEEP_BIN=$(TEST_BIN) PY=$(PY) bash tests/cluster/run.sh

# The images in README.md, from the published sine study.
docs-images: build
	$(BIN) simulate studies/paper-sine.json --run 2 --wheels 1,4 --out target/docs/sine-60
	$(BIN) run studies/asymmetric.json --out target/docs/asymmetric --force --quiet
	$(BIN) plot target/docs/asymmetric
	$(BIN) run studies/vehicle-sweep.toml --out target/docs/vehicle-sweep --force --quiet
	$(BIN) plot target/docs/vehicle-sweep
	$(BIN) plot target/docs/vehicle-sweep --metric r_max
	$(BIN) plot target/docs/vehicle-sweep --metric dlc
	$(BIN) run studies/critical-speed.json --out target/docs/critical-speed --force --quiet
	$(BIN) plot target/docs/critical-speed
	mkdir -p docs
	cp target/docs/sine-60/reaction_forces.png docs/reaction-forces-sine-60kmh.png
	cp target/docs/asymmetric/plots/t_lc_curves.png docs/t-lc-asymmetric.png
	cp target/docs/vehicle-sweep/plots/r_max_curves.png docs/r-max-vehicle-sweep.png
	cp target/docs/vehicle-sweep/plots/t_lc_curves.png docs/t-lc-vehicle-sweep.png
	cp target/docs/critical-speed/plots/critical_speed.png docs/critical-speed.png
	cp target/docs/vehicle-sweep/plots/dlc_curves.png docs/dlc-vehicle-sweep.png

bench: bench-core bench-yardstick bench-runner

bench-core:
	$(CARGO) bench -p ridesweep-core --bench solver

# The lean RK4 loop and `ridesweep run` end to end in one run (sine sweep, ISO class C).
bench-yardstick:
	$(CARGO) bench --bench yardstick

bench-runner: release
	bash bench/runner.sh

# PPW: the ISO profile's points per wavelength (32, the default).
PPW ?= 32
profile:
	$(CARGO) build --release -p ridesweep-core --example profile_sine
	valgrind --tool=callgrind --callgrind-out-file=target/callgrind.out target/release/examples/profile_sine 0.008 5 1
	callgrind_annotate target/callgrind.out | head -40
	$(CARGO) build --release -p ridesweep-core --example profile_iso
	valgrind --tool=callgrind --callgrind-out-file=target/callgrind-iso.out target/release/examples/profile_iso 2 $(PPW) 5 0
	callgrind_annotate target/callgrind-iso.out | head -30

clean-results:
	rm -rf results/*/
