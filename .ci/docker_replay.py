#!/usr/bin/env python3
"""Replay the Dockerfile's build stages on this host, without a Docker daemon.

The Dockerfile is parsed, not copied: every FROM, WORKDIR, ENV, COPY and RUN of the stages
up to the one named `build` is replayed as written, in a scratch folder. Each stage has a
folder standing for its file system (a stage FROM an earlier stage starts as a copy of
it; FROM an image starts empty). COPY copies from the build context (the repository less
what .dockerignore names) or from an earlier stage (--from), keeping modification times;
RUN runs with /bin/sh in the stage's WORKDIR with the stage's ENV. Tools a RUN installs
(`cargo install`) go where they would on this host.

  --fast   replay up to the first RUN that runs cargo on the copied manifest (the recipe
           step: manifest parsing, in seconds), and check that the recipe it wrote names
           every target `cargo metadata` finds in the context.
  --full   replay the build stages to the end, then check that the binary answers
           --version and `healthcheck` against a served database.

--context DIR and --dockerfile FILE replay another context (the self-test uses scratch
manifests). Exit 0 when the replay succeeds; otherwise the failing step and its output.
"""

import argparse
import fnmatch
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time


def instructions(text):
    """(line, keyword, argument) of each instruction, continuations joined."""
    out, buf, start = [], "", 0
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.rstrip()
        if not buf and (not line.strip() or line.lstrip().startswith("#")):
            continue
        if buf and line.lstrip().startswith("#"):
            continue
        if not buf:
            start = n
        if line.endswith("\\"):
            buf += line[:-1] + " "
            continue
        buf += line
        word, _, arg = buf.strip().partition(" ")
        out.append((start, word.upper(), arg.strip()))
        buf = ""
    return out


def ignored(rel, patterns):
    parts = rel.split(os.sep)
    return any(
        fnmatch.fnmatch(rel, p) or fnmatch.fnmatch(parts[0], p) or fnmatch.fnmatch(parts[-1], p)
        for p in patterns
    )


def make_context(src, dest):
    """The build context: `src` less what its .dockerignore names, times kept."""
    patterns = []
    ign = os.path.join(src, ".dockerignore")
    if os.path.exists(ign):
        patterns = [l.strip() for l in open(ign) if l.strip() and not l.startswith("#")]
    for root, dirs, files in os.walk(src):
        rel_root = os.path.relpath(root, src)
        dirs[:] = [d for d in dirs if not ignored(os.path.normpath(os.path.join(rel_root, d)), patterns)]
        for f in files:
            rel = os.path.normpath(os.path.join(rel_root, f))
            if ignored(rel, patterns):
                continue
            os.makedirs(os.path.join(dest, rel_root), exist_ok=True)
            shutil.copy2(os.path.join(root, f), os.path.join(dest, rel))


def copy_keeping_times(src, dst):
    if os.path.isdir(src):
        os.makedirs(dst, exist_ok=True)
        for name in os.listdir(src):
            copy_keeping_times(os.path.join(src, name), os.path.join(dst, name))
    else:
        os.makedirs(os.path.dirname(dst) or ".", exist_ok=True)
        shutil.copy2(src, dst)


class Stage:
    def __init__(self, name, root, env, workdir):
        self.name, self.root, self.env, self.workdir = name, root, dict(env), workdir

    def path(self, p):
        base = p if p.startswith("/") else os.path.join(self.workdir, p)
        return os.path.join(self.root, base.lstrip("/"))


def fail(line, what, output=""):
    sys.stderr.write(f"docker replay: Dockerfile line {line}: {what}\n{output}")
    sys.exit(1)


def run(line, cmd, stage):
    cwd = stage.path(".")
    os.makedirs(cwd, exist_ok=True)
    env = dict(os.environ)
    env.update(stage.env)
    started = time.time()
    p = subprocess.run(["/bin/sh", "-c", cmd], cwd=cwd, env=env, capture_output=True, text=True)
    print(f"  RUN (line {line}, {time.time() - started:.1f} s, exit {p.returncode}): {cmd[:100]}")
    if p.returncode != 0:
        fail(line, f"RUN failed (exit {p.returncode}): {cmd}", p.stdout[-4000:] + p.stderr[-4000:])


def replay(dockerfile, context_src, mode, scratch):
    text = open(dockerfile).read()
    context = os.path.join(scratch, "context")
    make_context(context_src, context)
    stages, stage, copied_manifest = {}, None, False
    for line, word, arg in instructions(text):
        if word == "FROM":
            m = re.match(r"(\S+)(?:\s+AS\s+(\S+))?", arg, re.IGNORECASE)
            base, name = m.group(1), (m.group(2) or f"stage{len(stages)}")
            if stage is not None and stage.name == "build":
                break  # the runtime stage is not replayed
            root = os.path.join(scratch, "stages", name)
            if base in stages:
                copy_keeping_times(stages[base].root, root)
                stage = Stage(name, root, stages[base].env, stages[base].workdir)
            else:
                os.makedirs(root, exist_ok=True)
                stage = Stage(name, root, {}, "/")
            stages[name] = stage
            print(f"stage {name} (from {base})")
        elif stage is None:
            continue
        elif word == "WORKDIR":
            stage.workdir = os.path.join(stage.workdir, arg)
            os.makedirs(stage.path("."), exist_ok=True)
        elif word == "ENV":
            for pair in shlex.split(arg):
                k, _, v = pair.partition("=")
                stage.env[k] = v
        elif word == "COPY":
            words = shlex.split(arg)
            src_root = context
            if words[0].startswith("--from="):
                src_root = stages[words[0].split("=", 1)[1]].root
                words = words[1:]
            *srcs, dst = words
            for s in srcs:
                src = os.path.join(src_root, s.lstrip("/"))
                target = stage.path(dst)
                if os.path.isdir(src):
                    copy_keeping_times(src, target)
                elif dst.endswith("/") or len(srcs) > 1:
                    copy_keeping_times(src, os.path.join(target, os.path.basename(s)))
                else:
                    copy_keeping_times(src, target)
                if os.path.exists(os.path.join(stage.path("."), "Cargo.toml")):
                    copied_manifest = True
        elif word == "RUN":
            run(line, arg, stage)
            if mode == "fast" and copied_manifest and re.search(r"\bcargo\b", arg):
                return stage, True
        # USER, EXPOSE, VOLUME, HEALTHCHECK, … change nothing a build step sees.
    return stage, False


def check_recipe(stage, context):
    """Every target cargo finds in the manifest has its stand-in in the recipe."""
    recipe = os.path.join(stage.path("."), "recipe.json")
    if not os.path.exists(recipe):
        fail(0, "the recipe step wrote no recipe.json")
    text = open(recipe).read()
    meta = subprocess.run(
        ["cargo", "metadata", "--no-deps", "--format-version", "1", "--offline"],
        cwd=context, capture_output=True, text=True,
    )
    if meta.returncode != 0:
        fail(0, "cargo metadata failed on the context", meta.stderr)
    targets = [t["name"] for p in json.loads(meta.stdout)["packages"] for t in p["targets"]]
    missing = [t for t in targets if f'"{t}"' not in text]
    if missing:
        fail(0, f"the recipe lacks targets of the manifest: {missing}")
    print(f"recipe names all {len(targets)} targets of the manifest")


def serve_and_check(binary, scratch):
    out = subprocess.run([binary, "--version"], capture_output=True, text=True)
    if out.returncode != 0 or "epec" not in out.stdout:
        fail(0, "the binary does not answer --version", out.stderr)
    print(f"binary: {out.stdout.strip()}")
    db = os.path.join(scratch, "replay.db")
    server = subprocess.Popen(
        [binary, "serve", "--bind", "127.0.0.1:0", "--db", db],
        stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
    )
    try:
        addr = None
        deadline = time.time() + 60
        while time.time() < deadline:
            line = server.stderr.readline()
            if not line:
                break
            m = re.search(r"listening on http://(\S+)", line)
            if m:
                addr = m.group(1)
                break
        if addr is None:
            fail(0, "the binary did not serve")
        hc = subprocess.run([binary, "healthcheck", "--url", f"http://{addr}/healthz"],
                            capture_output=True, text=True)
        if hc.returncode != 0:
            fail(0, "healthcheck failed against the served database", hc.stderr)
        print(f"healthcheck against http://{addr}: ok")
    finally:
        server.terminate()
        server.wait(timeout=30)


OLD_STYLE = """FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
RUN mkdir -p src benches \\
    && echo 'fn main() {}' > src/main.rs \\
    && touch src/lib.rs \\
    && for b in geometry ik_latency simulation; do echo 'fn main() {}' > "benches/$b.rs"; done \\
    && cargo build --release --locked --bin epec
"""


def self_test():
    """A scratch manifest with one bench more: the Dockerfile's recipe follows it, and a
    dependency layer of hand-listed stand-ins (the old one) fails in the fast replay."""
    here = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
    scratch = tempfile.mkdtemp(prefix="epec-docker-selftest-")
    try:
        ctx = os.path.join(scratch, "ctx")
        for item in ["Cargo.toml", "Cargo.lock", "Dockerfile", ".dockerignore", "src", "benches",
                     "migrations", "models"]:
            copy_keeping_times(os.path.join(here, item), os.path.join(ctx, item))
        with open(os.path.join(ctx, "Cargo.toml"), "a") as f:
            f.write('\n[[bench]]\nname = "scratch_extra"\nharness = false\n')
        with open(os.path.join(ctx, "benches", "scratch_extra.rs"), "w") as f:
            f.write("fn main() {}\n")
        me = [sys.executable, os.path.abspath(__file__), "--fast", "--context", ctx]
        good = subprocess.run(me, capture_output=True, text=True)
        if good.returncode != 0 or "recipe names all" not in good.stdout:
            fail(0, "self-test: the Dockerfile did not follow a manifest with an extra bench",
                 good.stdout + good.stderr)
        print("self-test: the recipe follows a manifest with an extra bench")
        old = os.path.join(scratch, "Dockerfile.old")
        open(old, "w").write(OLD_STYLE)
        bad = subprocess.run(me + ["--dockerfile", old], capture_output=True, text=True)
        if bad.returncode == 0 or "can't find" not in bad.stderr:
            fail(0, "self-test: hand-listed stand-ins were not caught", bad.stdout + bad.stderr)
        print("self-test: hand-listed stand-ins fail the fast replay, as they should")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--self-test", action="store_true")
    ap.add_argument("--fast", action="store_true")
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--context", default=os.path.join(os.path.dirname(__file__), ".."))
    ap.add_argument("--dockerfile")
    ap.add_argument("--keep", action="store_true", help="keep the scratch folder")
    a = ap.parse_args()
    if a.self_test:
        self_test()
        return
    if a.fast == a.full:
        ap.error("say --fast or --full")
    context = os.path.abspath(a.context)
    dockerfile = a.dockerfile or os.path.join(context, "Dockerfile")
    scratch = tempfile.mkdtemp(prefix="epec-docker-replay-")
    started = time.time()
    try:
        stage, stopped = replay(dockerfile, context, "fast" if a.fast else "full", scratch)
        if a.fast:
            if not stopped:
                fail(0, "no RUN ran cargo on the copied manifest")
            check_recipe(stage, os.path.join(scratch, "context"))
        else:
            serve_and_check(stage.path("target/release/epec"), scratch)
        print(f"docker replay ({'fast' if a.fast else 'full'}): ok in {time.time() - started:.0f} s")
    finally:
        if not a.keep:
            shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
