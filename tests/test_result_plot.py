#!/usr/bin/python3
"""ctest result_plot: plot/result_plot.py on the JSON of small real runs of the resos binary
(an estimate, a two- and a three-member optimisation); checks what the SVGs hold (axis labels,
member names, one marker per RESOS evaluation or fraction window), that a PNG is a PNG, that
`resos optimise --plot` draws through the same script, and that a file it cannot draw is one
line on stderr, exit status 1 and no output.

    /usr/bin/python3 tests/test_result_plot.py RESOS_BINARY SOURCE_DIR
"""
import json
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

RESOS, SOURCE = sys.argv[1], sys.argv[2]
SCRIPT = os.path.join(SOURCE, "plot", "result_plot.py")
failures = []


def check(condition, what):
    if not condition:
        failures.append(what)
        print("FAILED:", what)


def run(args):
    return subprocess.run(args, capture_output=True, text=True)


def markers(svg, gid):
    """The markers drawn under the SVG group `gid` (one <use> per point); -1 without the file or group."""
    if not os.path.isfile(svg):
        return -1
    for el in ET.parse(svg).iter():
        if el.get("id") == gid:
            return sum(1 for e in el.iter() if e.tag.endswith("use"))
    return -1


def component(name, d, share):
    return (f'[[component]]\nname = "{name}"\nshare = {share}\neigen_density = 0.64\n'
            f'psd = {{ type = "discrete", diameters = [{d}], shares = [100] }}\n')


def optimise(tmp, name, parts, extra):
    mix = os.path.join(tmp, name + ".toml")
    with open(mix, "w") as f:
        f.write(f'name = "{name}"\nshare_basis = "volume"\n' + "".join(component(*p) for p in parts))
    out = os.path.join(tmp, name + ".json")
    r = run([RESOS, "optimise", mix, "--n", "300", "--repeat", "2", "--threads", "1", "--eigen", "file", "--quiet", "--no-resume",
             "--json", out] + extra)
    check(r.returncode == 0, f"resos optimise {name}: {r.stderr}")
    return out


def plot(data, out):
    r = run(["/usr/bin/python3", SCRIPT, data, "-o", out])
    check(r.returncode == 0 and os.path.isfile(out), f"result_plot.py {data} -o {out}: {r.stderr}")
    return open(out, encoding="utf-8").read() if out.endswith(".svg") and os.path.isfile(out) else ""


with tempfile.TemporaryDirectory() as tmp:
    # two members: density against the share
    pair = optimise(tmp, "pair", [("fine beads", 1, 40), ("coarse beads", 2.5, 60)], ["--evaluations", "4"])
    svg = plot(pair, os.path.join(tmp, "pair.svg"))
    evaluations = len(json.load(open(pair))["evaluations"])
    check("packing density" in svg and "share of coarse beads" in svg, "binary: axis labels")
    check("CPM" in svg and "optimum" in svg, "binary: CPM curve and optimum in the legend")
    check(markers(os.path.join(tmp, "pair.svg"), "resos_points") == evaluations, "binary: one marker per RESOS evaluation")
    check(markers(os.path.join(tmp, "pair.svg"), "cpm_optimum") == 1, "binary: CPM's optimum marked")

    # three members: the ternary diagram
    three = optimise(tmp, "three", [("fine", 1, 30), ("middle", 1.6, 30), ("coarse", 2.5, 40)], ["--evaluations", "8"])
    svg = plot(three, os.path.join(tmp, "three.svg"))
    evaluations = len(json.load(open(three))["evaluations"])
    check(json.load(open(three))["method"] == "bayes", "ternary: three members are searched by the Gaussian process by default")
    check("RESOS Gaussian-process mean" in svg, "ternary: the process's mean drawn")
    for name in ("fine 100 %", "middle 100 %", "coarse 100 %", "RESOS packing density"):
        check(name in svg, f"ternary: label '{name}'")
    check(markers(os.path.join(tmp, "three.svg"), "resos_points") == evaluations, "ternary: one marker per RESOS evaluation")
    check(markers(os.path.join(tmp, "three.svg"), "optimum") == 1, "ternary: the optimum marked")
    png = os.path.join(tmp, "three.png")
    plot(three, png)
    check(os.path.isfile(png) and open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n", "ternary: a PNG file")

    # an estimate: the grading curve with the fraction windows and the local densities
    est = os.path.join(tmp, "estimate.json")
    r = run([RESOS, "estimate", os.path.join(SOURCE, "examples", "tridisperse.toml"), "--n", "400", "--repeat", "2", "--threads", "1",
             "--quiet", "--no-resume", "--json", est])
    check(r.returncode == 0, "resos estimate: " + r.stderr)
    svg_path = os.path.join(tmp, "estimate.svg")
    svg = plot(est, svg_path)
    result = json.load(open(est))
    for label in ("cumulative volume passing (%)", "diameter (mm)", "local density", "window"):
        check(label in svg, f"estimate: label '{label}'")
    windows = [f for f in result["setup"]["fraction"] if not f["empty"]]
    ids = {el.get("id") for el in ET.parse(svg_path).iter()}
    check(all(f"window_{f['index']}" in ids for f in windows), "estimate: every fraction's window drawn")
    check(markers(svg_path, "grading_curve") == len(result["distribution"]["diameter"]), "estimate: one point per class of the grading curve")
    packed = [s for s in result["fraction_summary"] if s["local_density_mean"] is not None]
    check(markers(svg_path, "local_densities") == len(packed), "estimate: one local density per packed fraction")

    # resos optimise --plot calls the same script
    mix = os.path.join(tmp, "pair.toml")
    drawn = os.path.join(tmp, "direct.svg")
    r = run([RESOS, "optimise", mix, "--n", "300", "--repeat", "2", "--threads", "1", "--eigen", "file", "--quiet", "--no-resume",
             "--evaluations", "3", "--plot", drawn])
    check(r.returncode == 0 and "share of coarse beads" in open(drawn).read(), "resos optimise --plot: " + r.stderr)
    check(not [f for f in os.listdir(tmp) if ".tmp" in f or f.startswith("direct.svg.")], "no temporary left beside the plot")

    # a file it cannot draw
    bad = os.path.join(tmp, "bad.json")
    with open(bad, "w") as f:
        f.write('{"command": "pack"}')
    for data, out in ((bad, os.path.join(tmp, "bad.svg")), (pair, os.path.join(tmp, "bad.pdf")), (os.path.join(tmp, "none.json"), os.path.join(tmp, "n.svg"))):
        r = run(["/usr/bin/python3", SCRIPT, data, "-o", out])
        check(r.returncode == 1 and r.stderr.count("\n") == 1 and not os.path.exists(out), f"bad input {data} -o {out}: {r.returncode} {r.stderr!r}")

print("result_plot: %d failure(s)" % len(failures))
sys.exit(1 if failures else 0)
