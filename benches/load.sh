#!/usr/bin/env bash
# Load test of the service (issue #5): a release build on a SQLite file seeded with 100,000
# correction vectors, on loopback, 32 connections (256 for placements at a held rate, below),
# 15 s per endpoint and tool. Endpoints:
# GET /healthz (before and after the write load), GET /v1/rovers/mer-b/corrections?near=…
# &radius_m=0.01, POST /v1/rovers/mer-b/placements (nearest lookup + IK + insert), and
# GET /healthz on the bare router (examples/bare_serve.rs: the same handler, no layers). It
# ends with the request-layer targets of issue #25 computed from the run's oha figures.
#
# Each endpoint is driven by two load generators, because they define latency differently:
#  - oha: the time each request took, as its connection saw it (per-request percentiles);
#  - wrk 4.1: the same closed loop, but its percentiles are "corrected" for coordinated
#    omission: for every response slower than twice the mean interval it adds the requests a
#    constant-rate client would have sent meanwhile. When the whole machine pauses (client
#    included), those synthetic requests are the pause, not the server.
# Two references in the same run show the machine's share of the tail:
#  - nginx answering a constant 200 (one worker process), under both generators;
#  - examples/stall_probe beside every run: late wake-ups (> 10 ms) of a thread that sleeps
#    1 ms at a time, i.e. time the virtual machine was not running.
#
# Run from the repository root: bash benches/load.sh
# Needs wrk and nginx (apt-get installs them when missing) and oha (built once with
# `cargo install --locked` into target/load-tools). Traffic goes to 127.0.0.1 only.
# EPEC_LOAD_DB=path keeps the seeded database there and reuses it on the next run.
# EPEC_LOAD_BIN=path serves with another build of epec (to compare two versions on one
# database in one session; see benches/README.md).
set -euo pipefail
PORT=${EPEC_LOAD_PORT:-18765}
N=${EPEC_LOAD_VECTORS:-100000}
DURATION=${EPEC_LOAD_DURATION:-15s}
CONNECTIONS=${EPEC_LOAD_CONNECTIONS:-32}
OHA_VERSION=1.16.0

missing=()
command -v wrk >/dev/null || missing+=(wrk)
command -v nginx >/dev/null || [ -x /usr/sbin/nginx ] || missing+=(nginx-light)
if [ ${#missing[@]} -gt 0 ]; then
  apt-get update -qq >/dev/null && apt-get install -y -qq "${missing[@]}" >/dev/null
fi
NGINX=$(command -v nginx || echo /usr/sbin/nginx)
OHA=target/load-tools/bin/oha
if ! "$OHA" --version 2>/dev/null | grep -q "$OHA_VERSION"; then
  echo "building oha $OHA_VERSION (once)..."
  cargo install --quiet --locked oha --version "$OHA_VERSION" --root target/load-tools
fi
cargo build --release --quiet --bin epec --example load_seed --example stall_probe --example bare_serve

work=$(mktemp -d)
trap 'kill "$server" ${bare_server:-} 2>/dev/null || true; wait "$server" 2>/dev/null || true; [ -f "$work/nginx/nginx.pid" ] && kill "$(cat "$work/nginx/nginx.pid")" 2>/dev/null; rm -rf "$work"' EXIT
db=${EPEC_LOAD_DB:-$work/load.db}
fresh=1
[ -f "$db" ] && fresh=0
EPEC_BIN=${EPEC_LOAD_BIN:-./target/release/epec}
echo "server: $EPEC_BIN ($("$EPEC_BIN" --version))"
# One planner token for the whole load (a new name each run, so a kept database works).
TOKEN=$("$EPEC_BIN" token create --db "$db" --name "load-$(date +%s%N)" --role planner --raw)
export EPEC_LOAD_TOKEN=$TOKEN
# The load comes from one token at thousands of requests a second, far beyond the
# per-token rate limit meant for people and scripts; the limit is lifted for it.
"$EPEC_BIN" serve --db "$db" --bind "127.0.0.1:$PORT" --rate-limit-per-s 0 2>"$work/server.log" &
server=$!
up() { # up URL LOG: wait up to 60 s for URL, or stop the run with LOG
  for _ in $(seq 600); do curl -sf "$1" >/dev/null && return 0; sleep 0.1; done
  echo "no answer from $1; its log:" >&2
  cat "$2" >&2
  exit 1
}
up "http://127.0.0.1:$PORT/healthz" "$work/server.log"
base="http://127.0.0.1:$PORT"
# The bare router (examples/bare_serve.rs) on a database of its own; it idles until its turn.
BARE_PORT=$((PORT + 2))
./target/release/examples/bare_serve "$work/bare.db" "127.0.0.1:$BARE_PORT" 2>"$work/bare.log" &
bare_server=$!
up "http://127.0.0.1:$BARE_PORT/healthz" "$work/bare.log"
bare="http://127.0.0.1:$BARE_PORT"
if [ "$fresh" = 1 ]; then
  ./target/release/examples/load_seed "$base" "$N" "$db.targets"
fi
echo "stored correction vectors: $(python3 -c "import sqlite3,sys; print(sqlite3.connect('file:'+sys.argv[1]+'?mode=ro', uri=True).execute('select count(*) from corrections').fetchone()[0])" "$db")"

# Targets: "x y z azimuth elevation" of reachable turret poses among the stored vectors.
awk -v base="$base" '{printf "%s/v1/rovers/mer-b/corrections?near=%s,%s,%s&radius_m=0.01&limit=100\n", base, $1, $2, $3}' \
  "$db.targets" > "$work/urls.txt"
awk '{printf "{\"sol\":1200,\"tool\":\"turret\",\"target\":{\"position_m\":[%s,%s,%s],\"azimuth_rad\":%s,\"elevation_rad\":%s},\"policy\":\"nearest\",\"max_distance_m\":0.1}\n", $1, $2, $3, $4, $5}' \
  "$db.targets" > "$work/bodies.txt"
cat > "$work/percentiles.lua" <<'LUA'
done = function(summary, latency, requests)
  local p = function(q) return latency:percentile(q) / 1000 end
  local e = summary.errors
  io.write(string.format("wrk | requests/s %.0f | p50 %.2f ms | p90 %.2f ms | p99 %.2f ms | p99.9 %.2f ms | max %.1f ms | %d requests, %d non-2xx, %d socket errors\n",
    summary.requests / (summary.duration / 1e6), p(50), p(90), p(99), p(99.9), latency.max / 1000,
    summary.requests, e.status, e.connect + e.read + e.write + e.timeout))
end
LUA
cat > "$work/corrections.lua" <<'LUA'
local paths = {}
for line in io.lines(os.getenv("EPEC_URLS")) do paths[#paths + 1] = line:match("^https?://[^/]+(/.*)$") end
local i = 0
request = function()
  i = i % #paths + 1
  return wrk.format("GET", paths[i], {["Authorization"] = "Bearer " .. os.getenv("EPEC_LOAD_TOKEN")})
end
LUA
cat > "$work/placements.lua" <<'LUA'
local bodies = {}
for line in io.lines(os.getenv("EPEC_BODIES")) do bodies[#bodies + 1] = line end
local i = 0
local headers = {["Content-Type"] = "application/json", ["Authorization"] = "Bearer " .. os.getenv("EPEC_LOAD_TOKEN")}
request = function()
  i = i % #bodies + 1
  return wrk.format("POST", "/v1/rovers/mer-b/placements", headers, bodies[i])
end
LUA
for f in corrections placements; do cat "$work/percentiles.lua" >> "$work/$f.lua"; done
export EPEC_URLS="$work/urls.txt" EPEC_BODIES="$work/bodies.txt"

mkdir -p "$work/nginx"
NGINX_PORT=$((PORT + 1))
cat > "$work/nginx/nginx.conf" <<NGINX
worker_processes 1;
pid $work/nginx/nginx.pid;
error_log $work/nginx/error.log;
events { worker_connections 1024; }
http {
  access_log off;
  server { listen 127.0.0.1:$NGINX_PORT; location / { default_type application/json; return 200 '{"status":"ok"}'; } }
}
NGINX
"$NGINX" -c "$work/nginx/nginx.conf" -p "$work/nginx" 2>/dev/null

seconds=${DURATION%s}
probe() {
  ./target/release/examples/stall_probe "$seconds" > "$work/probe.json" &
  probe_pid=$!
}
stalls() { wait "$probe_pid"; echo "    machine stalls during it: $(cat "$work/probe.json")"; }
oha_line() {
  python3 - "$1" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
s, p = d["summary"], d["latencyPercentiles"]
codes = d.get("statusCodeDistribution", {})
ok = sum(v for k, v in codes.items() if k.startswith("2"))
bad = sum(codes.values()) - ok
errors = d.get("errorDistribution", {})
ms = lambda k: (p.get(k) or 0) * 1e3
print(f"oha | requests/s {s['requestsPerSec']:.0f} | p50 {ms('p50'):.2f} ms | p90 {ms('p90'):.2f} ms | "
      f"p99 {ms('p99'):.2f} ms | p99.9 {ms('p99.9'):.2f} ms | max {s['slowest'] * 1e3:.1f} ms | "
      f"{ok + bad} responses, {bad} non-2xx, {sum(errors.values())} errors {errors or ''}")
PY
}
# measure TAG NAME OHA_ARGS... -- WRK_ARGS...   (oha's JSON is kept as $work/oha-TAG.json)
measure() {
  local tag=$1 name=$2
  shift 2
  local oha_args=() wrk_args=()
  while [ "$1" != "--" ]; do oha_args+=("$1"); shift; done
  shift
  wrk_args=("$@")
  echo "== $name"
  probe
  "$OHA" --no-tui --output-format json -w -c "$CONNECTIONS" -z "$DURATION" "${oha_args[@]}" > "$work/oha-$tag.json"
  echo "    $(oha_line "$work/oha-$tag.json")"
  stalls
  probe
  echo "    $(wrk -t1 -c"$CONNECTIONS" -d"$DURATION" "${wrk_args[@]}" | grep '^wrk |')"
  stalls
}
auth=(-H "Authorization: Bearer $TOKEN")
placement_oha=(-m POST -T application/json "${auth[@]}" -Z "$work/bodies.txt" "$base/v1/rovers/mer-b/placements")
measure healthz "GET /healthz" "$base/healthz" -- -s "$work/percentiles.lua" "$base/healthz"
measure bare "GET /healthz, bare router (the same handler and state, no request layers)" "$bare/healthz" -- -s "$work/percentiles.lua" "$bare/healthz"
measure near "GET /v1/rovers/mer-b/corrections?near=...&radius_m=0.01" "${auth[@]}" --urls-from-file "$work/urls.txt" -- -s "$work/corrections.lua" "$base"
measure placements "POST /v1/rovers/mer-b/placements (nearest lookup + IK + insert)" "${placement_oha[@]}" -- -s "$work/placements.lua" "$base"
# Placements' latency at the issue's throughput. In the closed loop above, 32 connections
# each wait for their answer, so the mean latency is 32 / throughput whatever the server
# does (Little's law: 6.4 ms at 5,000 req/s), and its p99 measures the queue the load
# generator builds at saturation. Here oha offers a held 5,100 req/s instead (2 % over
# the target, so that "answered >= 5,000" can be met), and with --latency-correction
# times each request from when it was due, so a server that falls behind the rate is
# charged for the wait.
# A held rate needs connections to spare: a connection carries one request at a time, so
# C connections can send at most C / latency requests a second, and at 5,100 req/s the
# 32 above run out as soon as answers take 32 / 5,100 = 6.3 ms. Past that the generator
# itself holds requests back, and the wait it adds is charged to the server. 256
# connections keep up with the rate until answers take 256 / 5,100 = 50 ms, five times
# the 10-ms target; idle ones cost the server nothing.
HELD_CONNECTIONS=${EPEC_LOAD_HELD_CONNECTIONS:-256}
echo "== POST /v1/rovers/mer-b/placements offered at a held 5,100 req/s (oha -q 5100 --latency-correction, $HELD_CONNECTIONS connections)"
probe
"$OHA" --no-tui --output-format json -w -c "$HELD_CONNECTIONS" -z "$DURATION" -q 5100 --latency-correction \
  "${placement_oha[@]}" > "$work/oha-placements-held.json"
echo "    $(oha_line "$work/oha-placements-held.json")"
stalls
measure healthz2 "GET /healthz (again, after the write load)" "$base/healthz" -- -s "$work/percentiles.lua" "$base/healthz"
measure nginx "reference: nginx 1 worker, constant 200" "http://127.0.0.1:$NGINX_PORT/" -- -s "$work/percentiles.lua" "http://127.0.0.1:$NGINX_PORT/"
# The two ratios again, from alternating rounds: /healthz, the bare router and `near`, 5 s
# each, three times over. Back-to-back runs of one build on this 2-core machine differ by
# ±10 % (benches/README.md), as much as the 15 % the first target allows, and the
# 15-s measurements above are minutes apart; within a round the three are seconds apart.
echo "== alternating rounds: GET /healthz, the bare router, near (oha, 5 s each, 3 rounds)"
for round in 1 2 3; do
  "$OHA" --no-tui --output-format json -w -c "$CONNECTIONS" -z 5s "$base/healthz" > "$work/oha-alt-healthz-$round.json"
  "$OHA" --no-tui --output-format json -w -c "$CONNECTIONS" -z 5s "$bare/healthz" > "$work/oha-alt-bare-$round.json"
  "$OHA" --no-tui --output-format json -w -c "$CONNECTIONS" -z 5s "${auth[@]}" --urls-from-file "$work/urls.txt" > "$work/oha-alt-near-$round.json"
done
# The request-layer targets (issue #25), from oha's figures of this one run.
python3 - "$work" <<'PY'
import json, sys
rate = lambda t: json.load(open(f"{sys.argv[1]}/oha-{t}.json"))["summary"]["requestsPerSec"]
p99 = lambda t: json.load(open(f"{sys.argv[1]}/oha-{t}.json"))["latencyPercentiles"]["p99"] * 1e3
h, b, n, p = rate("healthz"), rate("bare"), rate("near"), rate("placements")
print("== targets (oha, this run)")
print(f"    /healthz through the layers / bare router: {h / b:.3f} (target >= 0.85)")
print(f"    near / /healthz: {n / h:.3f} (target >= 0.80)")
print(f"    placements, closed loop: {p:.0f} req/s (target >= 5,000), p99 {p99('placements'):.2f} ms")
alt = lambda t, r: rate(f"alt-{t}-{r}")
rounds = [(alt("healthz", r) / alt("bare", r), alt("near", r) / alt("healthz", r)) for r in (1, 2, 3)]
for r, (hb, nh) in enumerate(rounds, 1):
    print(f"    round {r}: /healthz {alt('healthz', r):.0f}, bare {alt('bare', r):.0f}, near {alt('near', r):.0f} req/s")
med = lambda xs: sorted(xs)[1]
print(f"    alternating rounds, median of 3: /healthz / bare {med([a for a, _ in rounds]):.3f} (target >= 0.85), "
      f"near / /healthz {med([b for _, b in rounds]):.3f} (target >= 0.80)")
held = rate("placements-held")
print(f"    placements offered at 5,100 req/s: {held:.0f} req/s answered, p99 {p99('placements-held'):.2f} ms "
      f"(target >= 5,000 req/s answered with p99 <= 10 ms)")
PY
