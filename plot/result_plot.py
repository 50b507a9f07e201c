#!/usr/bin/python3
"""Diagrams of resos results (docs/optimise.md, "Diagrams"), run as

    /usr/bin/python3 plot/result_plot.py RESULT.json -o OUT.png|OUT.svg

An estimate's JSON (`resos estimate --json`) gives the grading curve: cumulative volume % passing
against log diameter, as a sieve analysis is drawn, with the fraction bounds t_i, each fraction's
window (t_{i-1}, rho_i t_i] and, below, each fraction's local density. An optimise JSON
(`resos optimise --json`) gives density against the share for two members, a ternary diagram
for three, and the evaluations in order for more. The kind is told by the keys. Exit status 0
with OUT written; 1 with one line on stderr for a file it cannot draw.
"""
import argparse
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
matplotlib.rcParams["svg.fonttype"] = "none"  # text stays text in an SVG (searchable, testable)
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.tri as mtri  # noqa: E402


class Unreadable(Exception):
    """A file this script cannot draw: the message is the one line it prints."""


def need(d, *keys):
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            raise Unreadable(f"missing key '{k}'")
        d = d[k]
    return d


# ---- an estimate: the grading curve, fraction bounds and windows, local densities -------------

def grading_curve(result):
    dist = need(result, "distribution")
    d, p = need(dist, "diameter"), need(dist, "probability")
    if len(d) != len(p) or not d:
        raise Unreadable("distribution: diameter and probability differ in length or are empty")
    pairs = sorted(zip(d, p))
    volume = [q * x ** 3 for x, q in pairs]
    total = sum(volume)
    passing, acc = [], 0.0
    for v in volume:
        acc += v
        passing.append(100.0 * acc / total)
    return [x for x, _ in pairs], passing


def draw_estimate(result, out):
    unit = result.get("mixture", {}).get("unit", "")
    diam, passing = grading_curve(result)
    fractions = [f for f in need(result, "setup", "fraction") if not f.get("empty")]
    local = {s["fraction"]: s for s in result.get("fraction_summary", [])}
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True, gridspec_kw={"height_ratios": [3, 1.4]})
    top.plot(diam, passing, "-o", ms=3, color="black", gid="grading_curve", label="mixture (volume)")
    for k, f in enumerate(fractions):
        top.axvline(f["upper"], color="tab:blue", lw=0.8, ls="--")
        y = 5 + 90 * (k + 0.5) / len(fractions)
        lo = max(f["lower"], diam[0] * 0.9)
        top.plot([lo, f["window_upper"]], [y, y], color="tab:orange", lw=2.5, alpha=0.7, gid=f"window_{f['index']}")
        top.text(lo, y + 1.5, f"{f['index']}", fontsize=7, color="tab:orange")
    top.plot([], [], color="tab:blue", ls="--", lw=0.8, label="fraction bounds $t_i$")
    top.plot([], [], color="tab:orange", lw=2.5, label=r"window $(t_{i-1}, \rho_i t_i]$")
    top.set_xscale("log")
    top.set_ylim(0, 100)
    top.set_ylabel("cumulative volume passing (%)")
    est = result.get("estimate", {})
    se = est.get("stderr")
    title = f"{result.get('mixture', {}).get('name', '')}: RESOS {est.get('mean', float('nan')):.4f}"
    top.set_title(title + (f" ± {se:.4f}" if se is not None else ""))
    top.legend(loc="upper left", fontsize=8)
    top.grid(True, which="both", alpha=0.3)
    xs, ys, es = [], [], []
    for f in fractions:
        s = local.get(f["index"])
        if s is None or s.get("local_density_mean") is None:
            continue
        lo = max(f["lower"], diam[0] * 0.9)
        xs.append(math.sqrt(lo * f["upper"]))
        ys.append(s["local_density_mean"])
        es.append(s.get("local_density_stderr") or 0.0)
        bottom.plot([lo, f["upper"]], [ys[-1], ys[-1]], color="tab:green", lw=2)
    bars = bottom.errorbar(xs, ys, yerr=es, fmt="o", color="tab:green", ms=4, capsize=3)
    bars.lines[0].set_gid("local_densities")
    bottom.set_ylabel("local density")
    bottom.set_xlabel(f"diameter ({unit})" if unit else "diameter")
    bottom.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out)


# ---- an optimise result: binary curve, ternary diagram, or the evaluations in order ------------

def model_of(result):
    """The fitted model drawn over the evaluations: the response surface, or with --method bayes
    the Gaussian process's mean; and its label."""
    if result.get("gaussian_process"):
        return result["gaussian_process"], "Gaussian-process mean"
    return result.get("surface") or {}, "response surface"


def evaluations(result):
    ev = need(result, "evaluations")
    return ev, [e["shares"] for e in ev], [e["density"] for e in ev], [e.get("standard_error") or 0.0 for e in ev]


def draw_binary(result, out):
    members = [m["name"] for m in need(result, "members")]
    total = need(result, "total")
    ev, shares, dens, errs = evaluations(result)
    fig, ax = plt.subplots(figsize=(7.5, 5))
    cpm = sorted((p["shares"][1], p["density"]) for p in result["surrogate"].get("points", []))
    if cpm:
        ax.plot([x for x, _ in cpm], [y for _, y in cpm], color="tab:blue", gid="cpm_curve", label="CPM (K = inf)")
    surface, label = model_of(result)
    pts = sorted((p["shares"][1], p["density"]) for p in surface.get("points", []))
    if pts:
        ax.plot([x for x, _ in pts], [y for _, y in pts], color="tab:red", ls="--", lw=1, gid="surface", label=label)
    bars = ax.errorbar([s[1] for s in shares], dens, yerr=errs, fmt="o", color="black", capsize=3, label="RESOS (± standard error)")
    bars.lines[0].set_gid("resos_points")
    opt = result.get("optimum")
    if opt:
        ax.plot([opt["shares"][1]], [opt["density"]], "*", ms=16, color="tab:red", gid="optimum", label=f"optimum {opt['shares'][1]:.1f} %")
        lo, hi = opt["range"][1]["lo"], opt["range"][1]["hi"]
        ax.axvspan(lo, hi, color="tab:red", alpha=0.12, label="within one standard error")
    so = result["surrogate"]["optimum"]
    ax.plot([so["shares"][1]], [so["density"]], "D", ms=7, color="tab:blue", gid="cpm_optimum", label=f"CPM optimum {so['shares'][1]:.1f} %")
    ax.set_xlim(0, total)
    ax.set_xlabel(f"share of {members[1]} (%, the rest {members[0]})")
    ax.set_ylabel("packing density")
    ax.set_title(result.get("mixture", {}).get("name", ""))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out)


def ternary_xy(shares, total):
    b, c = shares[1] / total, shares[2] / total
    return b + c / 2, c * math.sqrt(3) / 2


def contour(points, total):
    """Contours of density over points of the triangle; skipped when they span no area."""
    if len(points) < 3:
        return None
    xy = [ternary_xy(p["shares"], total) for p in points]
    try:
        tri = mtri.Triangulation([x for x, _ in xy], [y for _, y in xy])
    except (ValueError, RuntimeError):
        return None
    z = [p["density"] for p in points]
    if max(z) - min(z) <= 0:
        return None
    return tri, z


def side_ticks(ax, h, total):
    """Share ticks every 20 % along each side: member 1 on the base, 2 on the right, 0 on the left."""
    for k in range(0, 11, 2):
        t, pct = k / 10, f"{k * total / 10:g}"
        ax.text(t, -0.015, pct, ha="center", va="top", fontsize=6, color="dimgrey")
        ax.text(1 - t / 2 + 0.015, t * h, pct, ha="left", va="center", fontsize=6, color="dimgrey")
        ax.text((1 - t) / 2 - 0.015, (1 - t) * h, pct, ha="right", va="center", fontsize=6, color="dimgrey")


def draw_ternary(result, out):
    members = [m["name"] for m in need(result, "members")]
    total = need(result, "total")
    ev, shares, dens, _ = evaluations(result)
    fig, ax = plt.subplots(figsize=(10, 7))
    h = math.sqrt(3) / 2
    ax.plot([0, 1, 0.5, 0], [0, 0, h, 0], color="black", lw=1)
    for k in range(1, 10):  # 10 % guide lines parallel to each side
        t = k / 10
        ax.plot([t / 2, 1 - t / 2], [t * h, t * h], color="grey", lw=0.3)
        ax.plot([t, t / 2], [0, t * h], color="grey", lw=0.3)
        ax.plot([t, (1 + t) / 2], [0, (1 - t) * h], color="grey", lw=0.3)
    side_ticks(ax, h, total)
    cpm = contour(result["surrogate"].get("points", []), total)
    if cpm:
        cs = ax.tricontour(*cpm, levels=10, colors="tab:blue", linewidths=0.8)
        ax.clabel(cs, fontsize=6, fmt="%.3f")
        ax.plot([], [], color="tab:blue", lw=0.8, label="CPM (K = inf) contours")
    surface, label = model_of(result)
    surf = contour(surface.get("points", []), total)
    if surf:
        cf = ax.tricontourf(*surf, levels=12, cmap="Reds", alpha=0.6)
        fig.colorbar(cf, ax=ax, shrink=0.6, pad=0.02, label="RESOS " + label + " (packing density)")
    xy = [ternary_xy(s, total) for s in shares]
    sc = ax.scatter([x for x, _ in xy], [y for _, y in xy], c=dens, cmap="viridis", edgecolors="black", zorder=3, gid="resos_points")
    for k, (x, y) in enumerate(xy):  # evaluation numbers, as in the report's table
        ax.annotate(str(k + 1), (x, y), xytext=(4, 4), textcoords="offset points", fontsize=6)
    fig.colorbar(sc, ax=ax, shrink=0.6, pad=0.02, label="RESOS packing density (evaluations)")
    opt = result.get("optimum")
    if opt:
        x, y = ternary_xy(opt["shares"], total)
        ax.plot([x], [y], "*", ms=18, color="tab:red", zorder=4, gid="optimum", label=f"optimum {opt['density']:.4f}")
    so = result["surrogate"]["optimum"]
    x, y = ternary_xy(so["shares"], total)
    ax.plot([x], [y], "D", ms=7, color="tab:blue", zorder=4, gid="cpm_optimum", label=f"CPM optimum {so['density']:.4f}")
    ax.text(-0.03, -0.04, f"{members[0]} 100 %", ha="right", va="top", fontsize=9)
    ax.text(1.03, -0.04, f"{members[1]} 100 %", ha="left", va="top", fontsize=9)
    ax.text(0.5, h + 0.03, f"{members[2]} 100 %", ha="center", va="bottom", fontsize=9)
    ax.set_xlim(-0.12, 1.12)
    ax.set_ylim(-0.1, h + 0.08)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(f"{result.get('mixture', {}).get('name', '')}\npacking density (shares of {total:g} %)", fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(out)


def draw_sequence(result, out):
    members = [m["name"] for m in need(result, "members")]
    ev, shares, dens, errs = evaluations(result)
    fig, ax = plt.subplots(figsize=(8, 5))
    bars = ax.errorbar(range(1, len(dens) + 1), dens, yerr=errs, fmt="o", color="black", capsize=3, label="RESOS")
    bars.lines[0].set_gid("resos_points")
    ax.plot(range(1, len(dens) + 1), [e.get("cpm") for e in ev], "D", color="tab:blue", label="CPM (K = inf)")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("packing density")
    ax.set_title("members: " + ", ".join(members))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out)


def draw(result, out):
    if result.get("command") == "optimise" or "evaluations" in result:
        dim = need(result, "dimension")
        (draw_binary if dim == 1 else draw_ternary if dim == 2 else draw_sequence)(result, out)
    elif "distribution" in result and "setup" in result:
        draw_estimate(result, out)
    else:
        raise Unreadable("neither an estimate's nor an optimisation's JSON (no 'distribution' and 'setup', no 'evaluations')")


def main(argv):
    ap = argparse.ArgumentParser(description="draw a resos result JSON (estimate or optimise)")
    ap.add_argument("result")
    ap.add_argument("-o", "--output", required=True, help="OUT.png or OUT.svg")
    a = ap.parse_args(argv)
    ext = os.path.splitext(a.output)[1].lower()
    try:
        if ext not in (".png", ".svg"):
            raise Unreadable(f"{a.output}: give a .png or .svg file")
        try:
            with open(a.result, encoding="utf-8") as f:
                result = json.load(f)
        except (OSError, ValueError) as e:
            raise Unreadable(str(e).splitlines()[0])
        tmp = a.output + ".tmp" + ext
        try:
            draw(result, tmp)
            os.replace(tmp, a.output)
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
    except Unreadable as e:
        print(f"result_plot.py: {a.result}: {e}", file=sys.stderr)
        return 1
    except Exception as e:  # noqa: BLE001 -- any other failure is still one line and exit status 1
        print(f"result_plot.py: {a.result}: cannot draw it ({type(e).__name__}: {e})", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
