#!/usr/bin/env bash
# Runs the criterion solve benchmark (benches/solve.rs) and writes
# results/solve_bench.md: the command, the date, the commit, the machine's load
# before and after, and the table of medians (criterion's median estimate per
# case, with its 95% confidence interval).
#
#   bash launch_scripts/solve_bench.sh            # every case
#   bash launch_scripts/solve_bench.sh 10000      # only the cases matching 10000
#
# The machine is shared: compare cases of one run with each other (ratios), and
# read the load lines before quoting a number.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
FILTER="${1:-}"
OUT="results/solve_bench.md"
LOG="results/solve_bench.log"
CMD="cargo bench --bench solve${FILTER:+ -- $FILTER}"
mkdir -p results
CRITERION="target/criterion/solve"

# Build first, so that the load recorded is the benchmark's, not the compiler's.
cargo bench --bench solve --no-run --quiet
START_DATE="$(date -u '+%Y-%m-%d %H:%M:%S UTC')"
LOAD_BEFORE="$(cat /proc/loadavg)"
STARTED=$(date +%s)
# shellcheck disable=SC2086
cargo bench --bench solve ${FILTER:+-- "$FILTER"} 2>&1 | tee "$LOG"
LOAD_AFTER="$(cat /proc/loadavg)"
SECONDS_TAKEN=$(( $(date +%s) - STARTED ))

python3 - "$CRITERION" "$STARTED" > "$OUT.table" <<'PY'
import json, os, sys
root, started = sys.argv[1], float(sys.argv[2])
rows = []
for case in sorted(os.listdir(root)) if os.path.isdir(root) else []:
    for size in os.listdir(os.path.join(root, case)):
        est = os.path.join(root, case, size, "new", "estimates.json")
        # Only the cases this run measured (criterion keeps older ones).
        if not os.path.isfile(est) or os.path.getmtime(est) < started:
            continue
        with open(est) as f:
            m = json.load(f)["median"]
        ci = m["confidence_interval"]
        rows.append((int(size), case, m["point_estimate"], ci["lower_bound"], ci["upper_bound"]))
rows.sort()
print("| robots | case | median (ms) | 95% CI of the median (ms) |")
print("| ---: | --- | ---: | --- |")
for n, case, med, lo, hi in rows:
    print(f"| {n} | {case} | {med / 1e6:.3f} | [{lo / 1e6:.3f}, {hi / 1e6:.3f}] |")
PY

{
  echo "# Solve benchmark (criterion)"
  echo
  echo "Written by \`bash launch_scripts/solve_bench.sh${FILTER:+ $FILTER}\`; do not edit by hand."
  echo
  echo "- command: \`$CMD\` (benches/solve.rs: full solve, population 100, 100 iterations, 10 samples a case)"
  echo "- date: $START_DATE, $SECONDS_TAKEN s"
  echo "- commit: $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- src benches || echo ' (with uncommitted changes)')"
  echo "- machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"
  echo "- load average (1, 5, 15 min) before: ${LOAD_BEFORE% * *}; after: ${LOAD_AFTER% * *}"
  echo "  (a load above the core count means other work shared the cores: absolute times are then"
  echo "  inflated; ratios between cases of this run are the meaningful numbers)"
  echo "- criterion's full output: \`results/solve_bench.log\`"
  echo
  cat "$OUT.table"
} > "$OUT"
rm -f "$OUT.table"
echo "[solve_bench] wrote $OUT"
