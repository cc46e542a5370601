#!/usr/bin/env bash
# Runs every test of the project on a fresh machine (the README's test command,
# called by .ci/run):
#   1. launch_scripts/setup.sh (idempotent: venv with the rclpy wheels, the
#      coalition_msgs package built into it, the release build);
#   2. cargo fmt --check and cargo clippy -D warnings;
#   3. inside a network namespace of its own with only loopback (so no DDS packet
#      can leave the machine, whatever a test forgets): the Rust unit and
#      integration tests, then the rclpy scenario tests against the real node;
#   4. the example scenarios of tests/scenarios through launch_scripts/scenario.sh
#      (each in a loopback-only namespace of its own; reports in target/scenarios/).
# Extra arguments go to pytest (e.g. `-k namespace`) and skip step 4.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"

bash launch_scripts/setup.sh
echo "[test] cargo fmt --check"
cargo fmt --all -- --check
echo "[test] cargo clippy -D warnings"
cargo clippy --release --all-targets -- -D warnings
# Build the test binaries while the network is still there (crates.io).
cargo test --release --no-run --quiet
echo "[test] Rust tests and rclpy scenario tests, inside a loopback-only network namespace"
bash launch_scripts/netns_run.sh bash -c '
  set -euo pipefail
  cargo test --release --offline
  .venv/bin/python -m pytest tests/python -q -p no:cacheprovider "$@"
' netns "$@"
if [ "$#" -gt 0 ]; then
    echo "[test] pytest arguments given: the example scenarios are skipped"
    exit 0
fi
echo "[test] example scenarios through launch_scripts/scenario.sh"
for scenario in tests/scenarios/*.yaml; do
    bash launch_scripts/scenario.sh "$scenario" --out "target/scenarios/$(basename "$scenario" .yaml)"
done
