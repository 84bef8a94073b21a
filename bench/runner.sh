#!/usr/bin/env bash
# Runner benchmarks for `make bench`: throughput overhead against the core alone on a
# 100,000-run study, then peak memory of `ridesweep run` at 10,000 and 1,000,000 runs.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=target/release/ridesweep

cargo bench -p ridesweep-study --bench runner

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# Peak memory must not grow with the run count: the same study at 10k and 1M runs. Runs are
# short (road from 0.5 s, t_max 0.6 s) so that the 1M-run sweep takes about a minute.
study() { # n_speeds n_amplitudes file
cat > "$3" <<JSON
{ "name": "mem-$1x$2", "vehicle": { "preset": "gaz66" },
  "road": { "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5 },
  "speed_kmh": 60, "t_max_s": 0.6,
  "sweep": [ { "grid": { "road.amplitude_m": { "linspace": [0.03, 0.08, $2] },
                         "speed_kmh": { "linspace": [40, 90, $1] } } } ] }
JSON
}
study 1000 10 "$tmp/m10k.json"
study 1000 1000 "$tmp/m1m.json"
peak() { # study out -> prints "max_rss_kb wall_s"
python3 - "$BIN" "$1" "$2" <<'PY'
import resource, subprocess, sys, time
t = time.time()
subprocess.run([sys.argv[1], "run", sys.argv[2], "--out", sys.argv[3], "--quiet"], check=True)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, round(time.time() - t, 1))
PY
}
read -r m10k t10k < <(peak "$tmp/m10k.json" "$tmp/o10k")
read -r m1m t1m < <(peak "$tmp/m1m.json" "$tmp/o1m")
echo "peak memory of ridesweep run (default part size: 79 runs at 10,000, 2,000 at 1,000,000):"
printf "  %9s runs: %7.1f MB  (%s s)\n" 10000 "$(echo "$m10k/1024" | bc -l)" "$t10k"
printf "  %9s runs: %7.1f MB  (%s s)\n" 1000000 "$(echo "$m1m/1024" | bc -l)" "$t1m"
python3 -c "a,b=$m10k,$m1m; print(f'  ratio 1M / 10k: {b/a:.2f} (target: within 1.2)')"
