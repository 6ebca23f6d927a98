#!/usr/bin/env python3
"""Drive the README's three-sol workflow through a client generated from openapi.yaml.

`.ci/client.sh` generates the client with openapi-python-client and runs this against a
live server. The requests are the README's: each curl command of its section "The
three-sol workflow with curl" is read (method, path, body, whose token) and sent through
the generated client's function for that operation, with the body built by the client's
own model (`from_dict`); each answer is parsed by the client (so its enumerations and
models must accept what the server says) and compared with the JSON the README prints
after the command, to the digits printed. Then the README's history query, whose answer
must hold the sol-698 vector as printed, and the degradation report, compared likewise.

Exit 0 when every step answered as the README says; otherwise the first difference.
"""

import argparse
import decimal
import importlib
import json
import re
import subprocess
import sys


class Printed(float):
    """A number from the README that remembers how many digits it was printed with."""

    def __new__(cls, text):
        value = super().__new__(cls, float(text))
        value.text = text
        return value


def tolerance(p):
    """Half a unit in the last printed digit; integers are exact."""
    text = getattr(p, "text", None)
    if text is None:
        return 0.0
    exponent = decimal.Decimal(text).as_tuple().exponent
    return 0.5 * 10.0**exponent * (1 + 1e-9)


def misses(printed, actual, path=""):
    """Where `actual` differs from what the README prints (`"..."` members and trailing
    `"..."` items stand for what it leaves out)."""
    out = []
    if isinstance(printed, dict):
        if not isinstance(actual, dict):
            return [f"{path}: {actual!r}, README shows an object"]
        for k, v in printed.items():
            if k == "...":
                continue
            if k not in actual:
                out.append(f"{path}.{k}: missing")
            else:
                out += misses(v, actual[k], f"{path}.{k}")
    elif isinstance(printed, list):
        if not isinstance(actual, list):
            return [f"{path}: {actual!r}, README shows a list"]
        shown = printed[:-1] if printed and printed[-1] == "..." else printed
        if len(actual) < len(shown) or (shown is printed and len(actual) != len(printed)):
            out.append(f"{path}: {len(actual)} items, README shows {len(printed)}")
        for i, (p, a) in enumerate(zip(shown, actual)):
            out += misses(p, a, f"{path}[{i}]")
    elif isinstance(printed, float) and not isinstance(printed, bool):
        if not isinstance(actual, (int, float)) or abs(printed - actual) > tolerance(printed):
            out.append(f"{path}: {actual!r}, README shows {getattr(printed, 'text', printed)}")
    elif printed != actual:
        out.append(f"{path}: {actual!r}, README shows {printed!r}")
    return out


def section(readme, heading):
    start = readme.index(f"\n## {heading}")
    end = readme.find("\n## ", start + 4)
    return readme[start : end if end >= 0 else len(readme)]


def blocks(text):
    """The fenced blocks (language, body) of a README section, in order."""
    return re.findall(r"```(\w*)\n(.*?)```", text, flags=re.S)


def curl_commands(sh):
    """(method, path, body or None, token variable) of each curl command of a block."""
    text = re.sub(r"\n(?=\s)", " ", sh)
    out = []
    for line in text.splitlines():
        line = line.strip()
        if not line.startswith("curl "):
            continue
        method = "POST" if " -X POST " in line else "GET"
        path = re.search(r"\$API(\S+)", line).group(1)
        token = [v for v in re.findall(r'-H "\$(\w+)"', line) if v != "J"][0]
        body = re.search(r"-d '(.*?)'", line, flags=re.S)
        out.append((method, path, body.group(1) if body else None, token))
    return out


# The client function and body model of each README request, by path.
ROUTES = [
    (r"^/v1/rovers/([^/]+)/observations$", "observations.create_observation", "ObservationRequest", "rover"),
    (r"^/v1/rovers/([^/]+)/placements$", "placements.create_placement", "PlacementRequest", "rover"),
    (r"^/v1/placements/(\d+)/approve$", "placements.approve", "TransitionRequest", "id"),
    (r"^/v1/placements/(\d+)/uplink$", "placements.uplink", "TransitionRequest", "id"),
    (r"^/v1/placements/(\d+)/verification$", "placements.verify", "VerificationRequest", "id"),
    (r"^/v1/placements/(\d+)/review$", "reports.review", None, "id"),
    (r"^/v1/rovers/([^/]+)/reports/degradation$", "reports.degradation", None, "rover"),
]


def call(package, client, method, path, body):
    """Send one README request through the generated client: (status, parsed, raw)."""
    for pattern, function, model, param in ROUTES:
        m = re.match(pattern, path)
        if not m:
            continue
        module = importlib.import_module(f"{package}.api.{function}")
        value = m.group(1)
        kwargs = {param: int(value) if param == "id" else value, "client": client}
        if model is not None:
            models = importlib.import_module(f"{package}.models")
            kwargs["body"] = getattr(models, model).from_dict(json.loads(body))
        r = module.sync_detailed(**kwargs)
        return r.status_code, r.parsed, r.content
    raise SystemExit(f"no client function for the README's {method} {path}")


def as_dict(parsed):
    return parsed.to_dict() if hasattr(parsed, "to_dict") else parsed


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", required=True)
    ap.add_argument("--db", required=True)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--readme", default="README.md")
    ap.add_argument("--package", default="epec_client")
    args = ap.parse_args()
    client_mod = importlib.import_module(args.package)

    text = section(open(args.readme, encoding="utf-8").read(), "The three-sol workflow with curl")
    # The README's people: one token each, made with the CLI as the README does.
    tokens = {}
    for var, name, role in re.findall(
        r'(\w+)="Authorization: Bearer \$\(epec token create --db epec\.db --name (\w+) --role (\w+) --raw\)"',
        text,
    ):
        tokens[var] = subprocess.run(
            [args.bin, "token", "create", "--db", args.db, "--name", name, "--role", role, "--raw"],
            check=True, capture_output=True, text=True,
        ).stdout.strip()
    assert len(tokens) == 3, f"the README makes three tokens, found {sorted(tokens)}"
    clients = {
        var: client_mod.AuthenticatedClient(base_url=args.url, token=t, raise_on_unexpected_status=True)
        for var, t in tokens.items()
    }

    sent, compared, last = 0, 0, None
    answers = {}
    for lang, body in blocks(text):
        if lang == "sh":
            for method, path, payload, var in curl_commands(body):
                status, parsed, raw = call(args.package, clients[var], method, path, payload)
                assert 200 <= status < 300, f"{method} {path}: {status} {raw[:300]!r}"
                if path.endswith("/review"):
                    assert raw.startswith(b"<!DOCTYPE html>"), raw[:100]
                else:
                    assert parsed is not None, f"{method} {path}: the client parsed nothing"
                    last = (f"{method} {path}", as_dict(parsed))
                    answers[path] = last[1]
                sent += 1
        elif lang == "json":
            printed = json.loads(body, parse_float=Printed)
            request, actual = last
            diff = misses(printed, actual)
            assert not diff, f"{request} through the client differs from the README:\n" + "\n".join(diff)
            compared += 1
            last = None
    # Observation, plan, approve, uplink, verification, review page, report; the README
    # prints the answers of the observation, the plan, the verification and the report.
    assert sent >= 7 and compared >= 4, f"sent {sent}, compared {compared}"

    # The README's history query, through the client: the sol-698 vector as printed.
    query = re.search(r"GET \$API/v1/rovers/([\w-]+)/corrections\?(\S+)`", text)
    rover, params = query.group(1), dict(p.split("=") for p in query.group(2).split("&"))
    listing = importlib.import_module(f"{args.package}.api.corrections.list_corrections")
    r = listing.sync_detailed(
        rover=rover, client=clients["RILEY"], near=params["near"],
        radius_m=float(params["radius_m"]), sol_min=int(params["sol_min"]),
    )
    assert r.status_code == 200 and r.parsed is not None, r.content[:300]
    items = as_dict(r.parsed)["items"]
    first = json.loads(next(b for lang, b in blocks(text) if lang == "json"), parse_float=Printed)
    mine = [i for i in items if i["id"] == first["correction_id"]]
    assert len(mine) == 1, f"the sol-698 vector is not in the history: {items}"
    diff = misses({"sol": 698, "correction_m": first["correction_m"]}, mine[0])
    assert not diff, "history: " + "\n".join(diff)
    assert all(i["sol"] >= int(params["sol_min"]) for i in items), items
    print(f"client workflow: {sent} README requests through the generated client, "
          f"{compared} answers as printed, history holds the sol-698 vector")


if __name__ == "__main__":
    main()
