#!/usr/bin/env bash
# A new user's first minutes (issue #9): clone this repository, run the README's first
# command (`cargo run --release -- serve`) until /healthz answers, then its second
# (`cargo test --release --locked`) beside the running service, and print both times
# from the clone. Cargo runs with a fresh CARGO_HOME that holds only a copy of the
# downloaded crate registry (so nothing is compiled already, and nothing is downloaded
# during the timing). Needs port 8080 free, as the README's command binds it.
#
# Run from the repository root: bash benches/setup_time.sh
set -euo pipefail
repo=$(pwd)
work=$(mktemp -d)
trap 'pkill -f "$work/clone/target/release/epec serve" 2>/dev/null || true; rm -rf "$work"' EXIT
cargo fetch --locked --quiet
mkdir -p "$work/cargo-home"
cp -r "${CARGO_HOME:-$HOME/.cargo}/registry" "$work/cargo-home/"
export CARGO_HOME="$work/cargo-home"
t0=$(date +%s.%N)
git clone --quiet "$repo" "$work/clone"
cd "$work/clone"
cargo run --release -- serve > "$work/serve.log" 2>&1 &
until curl -sf http://127.0.0.1:8080/healthz > /dev/null; do sleep 0.5; done
t1=$(date +%s.%N)
cargo test --release --locked > "$work/test.log" 2>&1
t2=$(date +%s.%N)
tests=$(grep -E '^test result' "$work/test.log" | awk '{s += $4} END {print s}')
printf 'serve answering %.0f s after the clone; %s tests passed %.0f s after it\n' \
  "$(echo "$t1 - $t0" | bc)" "$tests" "$(echo "$t2 - $t0" | bc)"
