#!/usr/bin/env bash
# Load test of the service (issue #5): a release build on a fresh SQLite file seeded with
# 100,000 correction vectors, driven by wrk on loopback at 32 connections, 15 s per
# endpoint. Reports requests/s and latency percentiles for GET /healthz,
# GET /v1/rovers/mer-b/corrections?near=…&radius_m=0.01 and POST /v1/rovers/mer-b/placements.
#
# Two references are measured in the same run, to read the tails against:
#  - nginx answering a constant 200 with the same wrk settings (one worker process): the
#    tail this machine gives a minimal, mature server;
#  - examples/stall_probe beside every wrk run: how often and how long the machine itself
#    stopped running a sleeping thread (late wake-ups over 10 ms).
#
# Run from the repository root: bash benches/load.sh
# Needs wrk and nginx (installed with apt-get when missing). Traffic goes to 127.0.0.1 only.
set -euo pipefail
PORT=${EPEC_LOAD_PORT:-18765}
N=${EPEC_LOAD_VECTORS:-100000}
DURATION=${EPEC_LOAD_DURATION:-15s}
CONNECTIONS=${EPEC_LOAD_CONNECTIONS:-32}
missing=()
command -v wrk >/dev/null || missing+=(wrk)
command -v nginx >/dev/null || [ -x /usr/sbin/nginx ] || missing+=(nginx-light)
if [ ${#missing[@]} -gt 0 ]; then
  apt-get update -qq >/dev/null && apt-get install -y -qq "${missing[@]}" >/dev/null
fi
NGINX=$(command -v nginx || echo /usr/sbin/nginx)
cargo build --release --quiet --bin epec --example load_seed --example stall_probe
work=$(mktemp -d)
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; [ -f "$work/nginx/nginx.pid" ] && kill "$(cat "$work/nginx/nginx.pid")" 2>/dev/null; rm -rf "$work"' EXIT
# EPEC_LOAD_DB=path keeps the seeded database there and reuses it on the next run.
db=${EPEC_LOAD_DB:-$work/load.db}
fresh=1
[ -f "$db" ] && fresh=0
./target/release/epec serve --db "$db" --bind "127.0.0.1:$PORT" 2>"$work/server.log" &
server=$!
for _ in $(seq 600); do curl -sf "http://127.0.0.1:$PORT/healthz" >/dev/null && break; sleep 0.1; done
base="http://127.0.0.1:$PORT"
if [ "$fresh" = 1 ]; then
  ./target/release/examples/load_seed "$base" "$N" "$db.targets"
fi
cp "$db.targets" "$work/targets.txt"
echo "stored correction vectors: $(python3 -c "import sqlite3,sys; print(sqlite3.connect('file:'+sys.argv[1]+'?mode=ro', uri=True).execute('select count(*) from corrections').fetchone()[0])" "$db")"

cat > "$work/corrections.lua" <<'LUA'
local paths = {}
for line in io.lines(os.getenv("EPEC_TARGETS")) do
  local x, y, z = line:match("(%S+) (%S+) (%S+)")
  paths[#paths + 1] = string.format("/v1/rovers/mer-b/corrections?near=%s,%s,%s&radius_m=0.01&limit=100", x, y, z)
end
local i = 0
request = function()
  i = i % #paths + 1
  return wrk.format("GET", paths[i])
end
LUA
cat > "$work/placements.lua" <<'LUA'
local bodies = {}
for line in io.lines(os.getenv("EPEC_TARGETS")) do
  local x, y, z, az, el = line:match("(%S+) (%S+) (%S+) (%S+) (%S+)")
  bodies[#bodies + 1] = string.format('{"sol":1200,"tool":"turret","target":{"position_m":[%s,%s,%s],"azimuth_rad":%s,"elevation_rad":%s},"policy":"nearest","max_distance_m":0.1}', x, y, z, az, el)
end
local i = 0
local headers = {["Content-Type"] = "application/json", ["X-Epec-Actor"] = "load-test"}
request = function()
  i = i % #bodies + 1
  return wrk.format("POST", "/v1/rovers/mer-b/placements", headers, bodies[i])
end
LUA
cat > "$work/percentiles.lua" <<'LUA'
done = function(summary, latency, requests)
  local p = function(q) return latency:percentile(q) / 1000 end
  io.write(string.format("requests/s %.0f | p50 %.2f ms | p90 %.2f ms | p99 %.2f ms | p99.9 %.2f ms | max %.1f ms | %d requests\n",
    summary.requests / (summary.duration / 1e6), p(50), p(90), p(99), p(99.9), latency.max / 1000, summary.requests))
end
LUA
for f in corrections placements; do cat "$work/percentiles.lua" >> "$work/$f.lua"; done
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
export EPEC_TARGETS="$work/targets.txt"
seconds=${DURATION%s}
run() {
  echo "== $1"
  shift
  ./target/release/examples/stall_probe "$seconds" > "$work/probe.json" &
  probe=$!
  wrk -t1 -c"$CONNECTIONS" -d"$DURATION" "$@" | grep -E "^requests/s|Non-2xx|Socket errors"
  wait "$probe"
  echo "machine stalls during the run: $(cat "$work/probe.json")"
}
run "GET /healthz" -s "$work/percentiles.lua" "$base/healthz"
run "GET /v1/rovers/mer-b/corrections?near=...&radius_m=0.01" -s "$work/corrections.lua" "$base"
run "POST /v1/rovers/mer-b/placements (nearest lookup + IK + insert)" -s "$work/placements.lua" "$base"
run "GET /healthz (again, after the write load)" -s "$work/percentiles.lua" "$base/healthz"
run "reference: nginx 1 worker, constant 200 (same wrk settings)" -s "$work/percentiles.lua" "http://127.0.0.1:$NGINX_PORT/"
