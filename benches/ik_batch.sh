#!/usr/bin/env bash
# Times `epec arm ik --batch` on 100,000 targets: tool points on a grid-like spread in
# front of Opportunity's IDD, pointing down (elevation pi/2), as an ops batch would be.
# Run from the repository root: bash benches/ik_batch.sh
set -euo pipefail
cargo build --release --quiet
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 - "$work/targets.jsonl" <<'PY'
import json, random, sys
random.seed(7)
with open(sys.argv[1], "w") as f:
    for _ in range(100_000):
        x = random.uniform(0.75, 1.25); y = random.uniform(-0.45, 0.35); z = random.uniform(-0.05, 0.35)
        f.write(json.dumps({"target": [x, y, z, 0.0, 1.5707963267948966]}) + "\n")
PY
start=$(date +%s.%N)
./target/release/epec arm ik --rover mer-b --tool mi --batch < "$work/targets.jsonl" > "$work/out.jsonl"
end=$(date +%s.%N)
total=$(wc -l < "$work/out.jsonl")
errors=$(grep -c '"error"' "$work/out.jsonl" || true)
python3 -c "import sys; s=float(sys.argv[2])-float(sys.argv[1]); print(f'ik_batch: {sys.argv[3]} lines in {s:.2f} s ({int(sys.argv[3])/s:,.0f} lines/s), {sys.argv[4]} errors (unreachable targets)')" "$start" "$end" "$total" "$errors"
