#!/usr/bin/env bash
# Load test of the service (issue #5): a release build on a fresh SQLite file seeded with
# 100,000 correction vectors, driven by wrk on loopback at 32 connections, 15 s per
# endpoint. Reports requests/s and latency percentiles for GET /healthz,
# GET /v1/rovers/mer-b/corrections?near=…&radius_m=0.01 and POST /v1/rovers/mer-b/placements.
#
# Run from the repository root: bash benches/load.sh
# Needs wrk (installed with apt-get when missing). Traffic goes to 127.0.0.1 only.
set -euo pipefail
PORT=${EPEC_LOAD_PORT:-18765}
N=${EPEC_LOAD_VECTORS:-100000}
DURATION=${EPEC_LOAD_DURATION:-15s}
CONNECTIONS=${EPEC_LOAD_CONNECTIONS:-32}
if ! command -v wrk >/dev/null; then
  apt-get update -qq >/dev/null && apt-get install -y -qq wrk >/dev/null
fi
cargo build --release --quiet --bin epec --example load_seed
work=$(mktemp -d)
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; rm -rf "$work"' EXIT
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
local errors = 0
response = function(status, headers, body)
  if status ~= 201 then errors = errors + 1 end
end
LUA
export EPEC_TARGETS="$work/targets.txt"
run() {
  echo "== $1"
  shift
  wrk -t1 -c"$CONNECTIONS" -d"$DURATION" --latency "$@" | grep -E "Requests/sec|Latency|50%|90%|99%|Non-2xx|Socket errors"
}
run "GET /healthz" "$base/healthz"
run "GET /v1/rovers/mer-b/corrections?near=...&radius_m=0.01" -s "$work/corrections.lua" "$base"
run "POST /v1/rovers/mer-b/placements (nearest lookup + IK + insert)" -s "$work/placements.lua" "$base"
run "GET /healthz (again, after the write load)" "$base/healthz"
