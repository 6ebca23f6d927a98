#!/usr/bin/env bash
# A Python client generated from the committed openapi.yaml (openapi-python-client, from
# PyPI, pinned) drives the README's three-sol workflow, its history query and its
# degradation report against a live release server (.ci/client_workflow.py). The
# generator must not warn: every operation and answer is in the client.
# Needs the venv of .ci/run and a built target/release/epec.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${EPEC_CI_VENV:-target/ci-venv}
bin=target/release/epec
if [ ! -x "$venv/bin/openapi-python-client" ]; then
    "$venv/bin/pip" install --quiet --disable-pip-version-check openapi-python-client==0.29.1
fi
work=$(mktemp -d)
server=
trap '[ -n "$server" ] && kill "$server" 2>/dev/null; rm -rf "$work"' EXIT
# The generator formats with ruff, which it installs beside itself.
venv_bin=$(cd "$venv/bin" && pwd)
PATH="$venv_bin:$PATH" "$venv/bin/openapi-python-client" generate --path openapi.yaml \
    --config .ci/client_config.yaml --meta none --output-path "$work/epec_client" \
    >"$work/generate.log" 2>&1 || { cat "$work/generate.log" >&2; exit 1; }
if grep -qi "warning\|unable to" "$work/generate.log"; then
    echo "openapi-python-client warned on openapi.yaml:" >&2
    cat "$work/generate.log" >&2
    exit 1
fi
echo "client: generated $(find "$work/epec_client/api" -name '*.py' ! -name '__init__.py' | wc -l) operations"
db=$work/client.db
port=${EPEC_CLIENT_PORT:-18473}
RUST_LOG=error "$bin" serve --db "$db" --bind "127.0.0.1:$port" 2>"$work/serve.log" &
server=$!
up=
for _ in $(seq 300); do
    kill -0 "$server" 2>/dev/null || { cat "$work/serve.log" >&2; exit 1; }
    if "$bin" healthcheck --url "http://127.0.0.1:$port/healthz" >/dev/null 2>&1; then
        up=1
        break
    fi
    sleep 0.1
done
[ -n "$up" ] || { echo "the server did not answer /healthz within 30 s" >&2; cat "$work/serve.log" >&2; exit 1; }
PYTHONPATH="$work" "$venv/bin/python" .ci/client_workflow.py --url "http://127.0.0.1:$port" \
    --db "$db" --bin "$bin" --readme "${EPEC_CLIENT_README:-README.md}"
kill -TERM "$server"
status=0
wait "$server" || status=$?
server=
[ "$status" -eq 0 ] || { echo "the server exited with $status" >&2; cat "$work/serve.log" >&2; exit 1; }
