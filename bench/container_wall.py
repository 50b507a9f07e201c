#!/usr/bin/env python3
"""How much of the Fuller estimates' error the laboratory container's walls could explain, at most.

The engine packs a periodic cube: a bulk without walls. The measured densities of the glass
beads (data/validation/) come from a container whose walls loosen a layer of beads along them; the
eigen-densities show it: the 10 mm beads pack at 0.591 alone, the 0.44 mm beads at 0.645.

First-order wall layer: a layer of thickness ∝ d along the walls of a container of fixed size
loses a fixed share of its density, so a monodisperse packing loses the share
    1 − φ_d/φ_bulk ≈ c·d            (c = wall-layer loss per unit of diameter)
and a mixture, if each class loses in the mixture what it loses alone in proportion to its
volume share y_i,
    Φ_container ≈ Φ_bulk·(1 − c·Σ y_i d_i).
c comes from the eigen-densities alone (least squares through the origin, φ_bulk = the engine's
monodisperse density); the mixtures' measured densities are not used to set it. The second
assumption is an upper bound on the loss: next to a wall the fines fill some of the gaps the
coarse beads leave. For Fuller3 it is far too high: the direct packing at N = 10^6 (far less
small-box excess) is 0.7927, only 0.3 points above the measurement (bench/README.md).

Usage: /usr/bin/python3 bench/container_wall.py [--bulk 0.64162] [--results bench/results]
"""
import argparse
import csv
import json
import os


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--validation", default=os.path.join(here, "..", "data", "validation"))
    ap.add_argument("--results", default=os.path.join(here, "results"))
    ap.add_argument("--bulk", type=float, default=0.64162,
                    help="the engine's monodisperse density (bench/README.md, accuracy: N = 10^4, seeds 1-5)")
    ap.add_argument("--suffix", default="", help="results file suffix, e.g. -dmax045 for resos-fuller3-dmax045.json")
    a = ap.parse_args()

    eigen = [(float(r["diameter_mm"]), float(r["eigen_density"]))
             for r in read_csv(os.path.join(a.validation, "glass_beads_eigen_density.csv"))]
    loss = [(d, 1.0 - phi / a.bulk) for d, phi in eigen]
    c = sum(d * l for d, l in loss) / sum(d * d for d, _ in loss)
    print(f"wall-layer loss per mm from the eigen-densities (bulk {a.bulk}): c = {c:.5f} /mm")
    for d, l in loss:
        print(f"  d = {d:6.3f} mm: measured loss {100 * l:+6.2f} %, c·d {100 * c * d:+6.2f} %")

    shares = {}
    for r in read_csv(os.path.join(a.validation, "glass_beads_composition.csv")):
        shares.setdefault(r["mixture"], []).append((float(r["diameter_mm"]), float(r["mass_percent"]) / 100))
    measured = {r["mixture"]: float(r["measured"]) / 100 for r in read_csv(os.path.join(a.validation, "glass_beads_measured.csv"))}

    print(f"\n{'mixture':9} {'RESOS':>8} {'Σy·d mm':>8} {'wall loss':>9} {'corrected':>9} {'measured':>8} {'error':>6} {'after':>6}")
    before, after = [], []
    for name in sorted(measured):
        path = os.path.join(a.results, f"resos-{name.lower()}{a.suffix}.json")
        if not os.path.exists(path):
            path = os.path.join(a.results, f"resos-{name.lower()}.json")
        est = json.load(open(path))["estimate"]["mean"]
        total = sum(y for _, y in shares[name])
        dbar = sum(d * y for d, y in shares[name]) / total
        wall = c * dbar
        corrected = est * (1.0 - wall)
        e0, e1 = 100 * (est - measured[name]), 100 * (corrected - measured[name])
        before.append(abs(e0))
        after.append(abs(e1))
        print(f"{name:9} {est:8.4f} {dbar:8.3f} {100 * wall:8.2f}% {corrected:9.4f} {measured[name]:8.4f} {e0:+6.2f} {e1:+6.2f}")
    print(f"mean absolute error: {sum(before) / len(before):.2f} points in the periodic bulk, "
          f"{sum(after) / len(after):.2f} with the first-order container wall (an upper bound on the wall's loss)")


if __name__ == "__main__":
    main()
