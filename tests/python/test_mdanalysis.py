#!/usr/bin/python3
"""MDAnalysis opens resos snapshots with the snippet of docs/outputs.md ("### MDAnalysis"):
positions, box and radii as h5py reads them, for a pack and for estimate snapshots; and the radial
distribution function of a monodisperse packing, computed by MDAnalysis, peaks at contact r = d.
The h5py snippet ("### h5py") runs too. Usage: test_mdanalysis.py RESOS_BINARY"""

import glob
import warnings

import h5py
import numpy as np

import support
from support import check

warnings.simplefilter("ignore", DeprecationWarning)


def opened_right(path):
    """The docs' MDAnalysis snippet on `path`, checked against h5py; returns its universe."""
    u = support.run_snippet(support.doc_snippet("### MDAnalysis"), path)["u"]
    with h5py.File(path, "r") as f:
        t = f["particles/trajectory"]
        xyz, r, L = t["position/value"][0], t["radius"][()], t["box/edges/value"][0]
        unit = t["radius"].attrs["unit"]
    check(isinstance(unit, str), "%s: the unit attribute is %r, not text" % (path, unit))
    check(u.atoms.n_atoms == len(r), "%s: MDAnalysis sees %d atoms, the file %d" % (path, u.atoms.n_atoms, len(r)))
    check(np.allclose(u.atoms.positions, xyz, rtol=1e-6, atol=0), "%s: positions differ from h5py's" % path)
    check(np.allclose(u.dimensions, [*L, 90, 90, 90], rtol=1e-6), "%s: box %s, expected %s" % (path, u.dimensions, L))
    check(np.allclose(u.atoms.radii, r, rtol=1e-6), "%s: radii differ" % path)
    return u


def first_peak_at_contact(u, d):
    from MDAnalysis.analysis.rdf import InterRDF
    rdf = InterRDF(u.atoms, u.atoms, nbins=300, range=(0.5 * d, 2.0 * d), exclusion_block=(1, 1)).run()
    peak = rdf.results.bins[int(np.argmax(rdf.results.rdf))]
    width = 1.5 * d / 300
    check(abs(peak - d) <= width, "the RDF's first peak is at r = %.5f, contact d = %.5f" % (peak, d))
    inside = rdf.results.bins < d * (1 - 1e-3) - width  # bins wholly inside the contact distance
    check(np.all(rdf.results.rdf[inside] == 0), "pairs closer than contact: g(r) > 0 below r = d")
    check(rdf.results.rdf.max() > 5, "no contact peak: max g(r) = %.2f" % rdf.results.rdf.max())


def test(resos, folder):
    mono = support.pack_snapshot(resos, folder, "monodisperse.toml", n=2000)
    h5py_vars = support.run_snippet(support.doc_snippet("### h5py"), mono)
    check(h5py_vars["xyz"].shape == (2000, 3), "h5py snippet: positions %s" % (h5py_vars["xyz"].shape,))
    check(abs(h5py_vars["phi"] - 0.64) < 0.03, "h5py snippet: phi = %g" % h5py_vars["phi"])
    check(h5py_vars["mixture"].endswith("monodisperse.toml"), "h5py snippet: mixture %r" % h5py_vars["mixture"])
    u = opened_right(mono)
    d = 2 * float(u.atoms.radii[0])
    first_peak_at_contact(u, d)
    files = sorted(glob.glob(support.estimate_snapshots(resos, folder) + "/*.h5"))
    check(len(files) == 2, "estimate wrote %d snapshots, expected 2" % len(files))
    for path in files:
        opened_right(path)


if __name__ == "__main__":
    support.main(test)
