#!/usr/bin/env bash
# Fuzz a live release server against the committed openapi.yaml with schemathesis: all
# checks, every phase (examples, coverage, fuzzing, stateful), bounded so that the step
# takes a few minutes. Needs the venv of .ci/run and a built target/release/epec.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${EPEC_CI_VENV:-target/ci-venv}
bin=target/release/epec
work=$(mktemp -d)
trap 'kill "$server" 2>/dev/null || true; rm -rf "$work"' EXIT
db=$work/st.db
token() { "$bin" token create --db "$db" --name "$1" --role "$2" --raw; }
EPEC_ST_VIEWER=$(token st-viewer viewer)
EPEC_ST_PLANNER=$(token st-planner planner)
EPEC_ST_REVIEWER=$(token st-reviewer reviewer)
EPEC_ST_OPERATOR=$(token st-operator operator)
EPEC_ST_VERIFIER=$(token st-verifier operator)
EPEC_ST_ADMIN=$(token st-admin admin)
export EPEC_ST_VIEWER EPEC_ST_PLANNER EPEC_ST_REVIEWER EPEC_ST_OPERATOR EPEC_ST_VERIFIER EPEC_ST_ADMIN
port=${EPEC_ST_PORT:-18471}
# The fuzzer sends thousands of requests a second from each token, and its auth checks
# many without one: lift both rate limits (their 429s are tested in tests/it/auth.rs and
# tests/it/integrity.rs), keep everything else at its default.
RUST_LOG=error "$bin" serve --db "$db" --bind "127.0.0.1:$port" --rate-limit-per-s 0 \
    --anonymous-rate-limit-per-s 0 2>"$work/serve.log" &
server=$!
# Wait up to 30 s for /healthz; a server that exits or never answers fails the step.
up=
for _ in $(seq 300); do
    if ! kill -0 "$server" 2>/dev/null; then
        echo "the server exited before answering /healthz:" >&2
        cat "$work/serve.log" >&2
        exit 1
    fi
    if "$bin" healthcheck --url "http://127.0.0.1:$port/healthz" >/dev/null 2>&1; then
        up=1
        break
    fi
    sleep 0.1
done
if [ -z "$up" ]; then
    echo "the server did not answer /healthz within 30 s:" >&2
    cat "$work/serve.log" >&2
    exit 1
fi
st() {
    SCHEMATHESIS_HOOKS=schemathesis_hooks PYTHONPATH=.ci "$venv/bin/schemathesis" \
        --config-file .ci/schemathesis.toml run openapi.yaml \
        --url "http://127.0.0.1:$port" \
        --checks all \
        --workers 1 \
        --seed "${EPEC_ST_SEED:-1}" \
        --no-color "$@"
}
# Revocation last and alone: schemathesis reuses the token names it has seen in answers,
# so revoking during the main run would revoke the run's own tokens and end its
# authentication. (Revocation is tested end to end in tests/it/auth.rs.)
st --exclude-operation-id revoke_token "$@"
st --include-operation-id revoke_token --phases examples,coverage,fuzzing "$@"
# The server must have lived through the fuzzing, logged no error and no panic, and
# stop cleanly on SIGTERM (exit 0).
if ! kill -0 "$server" 2>/dev/null; then
    echo "the server died during fuzzing:" >&2
    cat "$work/serve.log" >&2
    exit 1
fi
kill -TERM "$server"
status=0
wait "$server" || status=$?
if [ "$status" -ne 0 ]; then
    echo "the server exited with status $status on SIGTERM:" >&2
    cat "$work/serve.log" >&2
    exit 1
fi
if grep -qiE "panicked|\"level\":\"ERROR\"| ERROR " "$work/serve.log"; then
    echo "the server logged an error or a panic during fuzzing:" >&2
    cat "$work/serve.log" >&2
    exit 1
fi
echo "schemathesis: the server lived, logged no error, and stopped cleanly"
