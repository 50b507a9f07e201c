#!/usr/bin/python3
"""`resos plot SNAPSHOT.h5` draws the cut the snapshot's positions give: in the SVG, one circle
per sphere cut (counted here independently, over all 27 periodic images of every sphere), in the
colour of its fraction or of active/boundary, the box edges, a title naming mixture, N, phi and
fraction; a PNG under FILE.png by default; a bad file gives one line and no picture.
Usage: test_plot.py RESOS_BINARY"""

import itertools
import os
import re
import xml.etree.ElementTree as ET

import h5py
import numpy as np

import support
from support import check

SVG = "{http://www.w3.org/2000/svg}"


def expected_cuts(path, axis, share):
    """(sphere, in-plane centre, radius) of every image of every sphere that crosses the plane
    x[axis] = share * L inside the square [0, L]^2 of the other two axes."""
    with h5py.File(path, "r") as f:
        t = f["particles/trajectory"]
        xyz, r, L = t["position/value"][0], t["radius"][()], float(t["box/edges/value"][0][0])
    plane = share * L
    others = [a for a in range(3) if a != axis]
    cuts = []
    for i in range(len(r)):
        home = np.mod(xyz[i], L)
        for shift in itertools.product((-1, 0, 1), repeat=3):
            c = home + L * np.array(shift)
            gap = c[axis] - plane
            if abs(gap) >= r[i]:
                continue
            rho = np.sqrt(r[i] ** 2 - gap ** 2)
            u, v = c[others[0]], c[others[1]]
            nearest = (min(max(u, 0), L), min(max(v, 0), L))
            if (u - nearest[0]) ** 2 + (v - nearest[1]) ** 2 < rho ** 2:
                cuts.append(i)
    return sorted(cuts)


def drawn(svg):
    """Sphere index and fill colour of each cut drawn, and the SVG's text."""
    root = ET.parse(svg).getroot()
    cuts = []
    for g in root.iter(SVG + "g"):
        if g.get("id", "").startswith("cut-"):
            path = g.find(SVG + "path")
            fill = re.search(r"fill:\s*(#[0-9a-f]{6})", path.get("style", ""))
            cuts.append((int(g.get("id").split("-")[1]), fill.group(1) if fill else None))
    words = " ".join("".join(t.itertext()) for t in root.iter(SVG + "text"))
    boxes = [g for g in root.iter(SVG + "g") if g.get("id") == "box-edges"]
    return cuts, words, len(boxes)


def test(resos, folder):
    snapshots = support.estimate_snapshots(resos, folder)
    h5 = os.path.join(snapshots, "rep0000_fraction0001.h5")
    with h5py.File(h5, "r") as f:
        fraction = f["particles/trajectory/fraction"][()]
        active = f["particles/trajectory/active"][()]
        phi = float(f["parameters/packing_density"][()])
    check(set(fraction) == {1, 2}, "fraction 1's sample holds fractions %s" % sorted(set(fraction)))

    svg = os.path.join(folder, "cut.svg")
    status, _, err = support.run([resos, "plot", h5, "-o", svg, "--axis", "x", "--position", "0.3"])
    check(status == 0, "resos plot failed (%d): %s" % (status, err))
    cuts, words, boxes = drawn(svg)
    want = expected_cuts(h5, 0, 0.3)
    check(len(want) > 20, "the test's cut holds only %d circles" % len(want))
    check(sorted(i for i, _ in cuts) == want, "%d circles drawn, %d sphere cuts expected" % (len(cuts), len(want)))
    check(boxes == 1, "box edges drawn %d times" % boxes)
    for text in ("lognormal delta = 0.2", "N = %d" % len(fraction), "\u03c6 = %.4f" % phi, "fraction 1", "cut x", "fraction 2"):
        check(text in words, "the SVG's text lacks %r: %s" % (text, words[:300]))
    colour = {}
    for i, fill in cuts:
        colour.setdefault(int(fraction[i]), set()).add(fill)
    check(all(len(c) == 1 for c in colour.values()) and len(set.union(*colour.values())) == len(colour),
          "one colour per fraction expected: %s" % colour)

    status, _, err = support.run([resos, "plot", h5, "-o", svg, "--colour", "active"])
    check(status == 0, "resos plot --colour active failed: %s" % err)
    cuts, words, _ = drawn(svg)
    check(sorted(i for i, _ in cuts) == expected_cuts(h5, 2, 0.5), "default cut z = 0.5 L: circles differ")
    by_kind = {}
    for i, fill in cuts:
        by_kind.setdefault(bool(active[i]), set()).add(fill)
    check(set(by_kind) == {True, False} and by_kind[True].isdisjoint(by_kind[False]), "active/boundary colours: %s" % by_kind)
    check("active" in words and "boundary" in words, "legend lacks active/boundary")

    mono = support.pack_snapshot(resos, folder, "monodisperse.toml", n=500)
    status, _, err = support.run([resos, "plot", mono])
    png = os.path.splitext(mono)[0] + ".png"
    check(status == 0 and os.path.isfile(png), "default output %s not written: %s" % (png, err))
    with open(png, "rb") as f:
        check(f.read(8) == b"\x89PNG\r\n\x1a\n", "%s is not a PNG" % png)

    bad = os.path.join(folder, "bad.h5")
    with open(bad, "w") as f:
        f.write("not HDF5\n")
    status, _, err = support.run([resos, "plot", bad])
    check(status != 0 and err.count("\n") == 1 and "bad.h5" in err, "bad .h5: status %d, %r" % (status, err))
    check(not os.path.exists(os.path.join(folder, "bad.png")), "a picture was written for a bad file")


if __name__ == "__main__":
    support.main(test)
