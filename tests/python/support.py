"""Shared by the Python-tool tests (tests/python/CMakeLists.txt): snapshots made by the resos
binary with fixed seeds, the snippets of docs/outputs.md, and a failing check that says why."""

import os
import re
import shutil
import subprocess
import sys
import tempfile

SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class Failed(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failed(message)


def run(command, **kwargs):
    """Runs a command; returns (status, stdout, stderr) as text."""
    done = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)
    return done.returncode, done.stdout, done.stderr


def pack_snapshot(resos, folder, mixture="monodisperse.toml", n=2000, seed=3, name="packing.h5"):
    """`resos pack --snapshot` of an example mixture; returns the .h5 path."""
    h5 = os.path.join(folder, name)
    status, _, err = run([resos, "pack", os.path.join(SOURCE, "examples", mixture), "--n", str(n), "--seed", str(seed),
                          "--threads", "1", "--accuracy", "fast", "--quiet", "--snapshot", h5])
    check(status == 0, "resos pack failed: %s" % err)
    return h5


def estimate_snapshots(resos, folder, n=1500, seed=2):
    """`resos estimate --snapshots` of the log-normal example in 2 fractions, both packed (the
    first with boundary spheres: two fraction ids); returns the snapshot folder."""
    out = os.path.join(folder, "snapshots")
    status, _, err = run([resos, "estimate", os.path.join(SOURCE, "examples", "lognormal_0.2.toml"), "--n", str(n), "--fractions", "2",
                          "--seed", str(seed), "--threads", "1", "--accuracy", "fast", "--quiet", "--no-resume",
                          "--no-skip", "--snapshots", out])
    check(status == 0, "resos estimate failed: %s" % err)
    return out


def doc_snippet(heading):
    """The first ```python block after the heading `heading` in docs/outputs.md."""
    with open(os.path.join(SOURCE, "docs", "outputs.md"), encoding="utf-8") as f:
        text = f.read()
    at = text.find("\n" + heading + "\n")
    check(at >= 0, "docs/outputs.md has no heading %r" % heading)
    block = re.search(r"```python\n(.*?)```", text[at:], re.S)
    check(block is not None, "no python snippet under %r in docs/outputs.md" % heading)
    return block.group(1)


def run_snippet(code, path):
    """Executes a docs snippet on `path` (it names "packing.h5") and returns its variables."""
    variables = {}
    exec(compile(code.replace('"packing.h5"', repr(path)).replace('"packing.xdmf"', repr(os.path.splitext(path)[0] + ".xdmf")),
                 "docs/outputs.md", "exec"), variables)
    return variables


def main(test):
    """Runs test(resos, folder) in a fresh folder; prints the failure and exits 1 if it fails."""
    check_args = len(sys.argv) == 2 and os.access(sys.argv[1], os.X_OK)
    if not check_args:
        sys.stderr.write("usage: %s RESOS_BINARY\n" % sys.argv[0])
        sys.exit(2)
    folder = tempfile.mkdtemp(prefix="resos_pytest_")
    try:
        test(sys.argv[1], folder)
    except Failed as exc:
        sys.stderr.write("FAILED: %s\n" % exc)
        sys.exit(1)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    print("passed")
