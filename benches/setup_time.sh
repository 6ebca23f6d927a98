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
server=
# cargo (behind rustup's proxy) does not pass signals on to the program it runs: stop the
# epec process whose working folder is the clone, then cargo.
stop() {
  for pid in $(pgrep -f "target/release/epec serve" || true); do
    [ "$(readlink "/proc/$pid/cwd")" = "$work/clone" ] && kill "$pid"
  done
  [ -n "$server" ] && { kill "$server" 2>/dev/null; wait "$server" 2>/dev/null; }
  rm -rf "$work"
}
trap stop EXIT
if curl -s -o /dev/null http://127.0.0.1:8080/; then
  echo "port 8080 is in use: stop what listens there first" >&2
  exit 1
fi
cargo fetch --locked --quiet
mkdir -p "$work/cargo-home"
cp -r "${CARGO_HOME:-$HOME/.cargo}/registry" "$work/cargo-home/"
export CARGO_HOME="$work/cargo-home"
t0=$(date +%s.%N)
git clone --quiet "$repo" "$work/clone"
cd "$work/clone"
cargo run --release -- serve > "$work/serve.log" 2>&1 &
server=$!
until curl -sf http://127.0.0.1:8080/healthz > /dev/null; do
  if ! kill -0 "$server" 2>/dev/null; then
    echo "serve ended before it answered:" >&2
    tail -5 "$work/serve.log" >&2
    exit 1
  fi
  sleep 0.5
done
t1=$(date +%s.%N)
cargo test --release --locked > "$work/test.log" 2>&1
t2=$(date +%s.%N)
tests=$(grep -E '^test result' "$work/test.log" | awk '{s += $4} END {print s}')
printf 'serve answering %.0f s after the clone; %s tests passed %.0f s after it\n' \
  "$(echo "$t1 - $t0" | bc)" "$tests" "$(echo "$t2 - $t0" | bc)"
