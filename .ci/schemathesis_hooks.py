"""Schemathesis hooks for `.ci/run`: each operation is sent with the token of the person
who would make it, so that the two-person rule lets the stateful phase walk the whole
workflow (plan by a planner, approve by a reviewer, uplink by an operator, verify by a
second operator). Tokens come from the environment that `.ci/schemathesis.sh` sets."""

import os
import re
import uuid

import schemathesis

# (path pattern, method or None for any, environment variable of the token)
RULES = [
    (r"/approve$|/reject$", "POST", "EPEC_ST_REVIEWER"),
    (r"/uplink$", "POST", "EPEC_ST_OPERATOR"),
    (r"/verification$", "POST", "EPEC_ST_VERIFIER"),
    (
        r"/observations(/batch|/from-labels|/from-images)?$|/placements$|/cached-corrections$"
        r"|/identifications$|/propose$",
        "POST",
        "EPEC_ST_PLANNER",
    ),
    (r"^/v1/geometry/", "POST", "EPEC_ST_VIEWER"),
    (r"^/v1/(tokens|audit)|^/v1/rovers$|/arm-models$|/stereo-pairs$", None, "EPEC_ST_ADMIN"),
]


def token_for(method, path):
    for pattern, m, var in RULES:
        if re.search(pattern, path) and (m is None or m == method):
            return os.environ[var]
    return os.environ["EPEC_ST_VIEWER"]


@schemathesis.auth()
class PerRoleToken:
    # Schemathesis caches what `get` returns across operations, so the token is chosen in
    # `set`, which runs for every test case.
    def get(self, case, ctx):
        return "per-operation"

    def set(self, case, data, ctx):
        token = token_for(case.operation.method.upper(), case.operation.path)
        case.headers = case.headers or {}
        case.headers["Authorization"] = f"Bearer {token}"
        # The generator draws the same few Idempotency-Keys ("0", "00") for every request,
        # so in a walk every POST after the first would be a 409 key-reused: in the
        # stateful phase each request gets a key of its own (the other phases keep the
        # drawn ones, and their 409s are checked against the schema).
        phase = getattr(getattr(case, "meta", None), "phase", None)
        if getattr(phase, "name", None) == "stateful" and "Idempotency-Key" in case.headers:
            case.headers["Idempotency-Key"] = uuid.uuid4().hex
