#!/usr/bin/python3
"""Independent check of a resos packing snapshot (H5MD 1.1, see docs/outputs.md).

Opens the file with h5py, validates the H5MD layout, and recomputes from the stored spheres
  packing_density       phi = sum (4/3) pi r^3 / V_box                (all spheres)
  max_relative_overlap  max over pairs of 1 - r_ij / (R_i + R_j), minimum image, 0 if none
and prints one JSON object on stdout:
  {"n", "box_length", "packing_density", "max_relative_overlap", ...}
Extra keys: n_active, n_boundary, packing_density_active, local_density
(= V_active / (V_box - V_boundary), the RESOS local density), max_overlap_pair, d_max_over_L,
minimum_image_valid, fractions, frame, unit (of the positions, else of the radii or box),
xdmf ("ok" | "missing"). With --diameters FILE the
spheres' diameters go to FILE, one per line.

Pairs are found by brute force (numpy, blocks) up to --brute-force-limit spheres (default 2000)
and through a periodic cell grid above that (the few spheres far larger than the rest are checked
against all others directly); both find every overlapping pair.

Exit status: 0 valid; 1 the overlap exceeds --max-overlap (JSON still printed);
2 the file is missing, unreadable or breaks the layout (message on stderr).
Run with /usr/bin/python3 (Debian's h5py and numpy).
"""

import argparse
import json
import math
import os
import sys
import xml.etree.ElementTree as ET

try:
    import h5py
    import numpy as np
except ImportError as exc:  # pragma: no cover - environment problem, not a snapshot problem
    sys.stderr.write("check_snapshot: error: needs h5py and numpy (use /usr/bin/python3): %s\n" % exc)
    sys.exit(2)

PARTICLES = "particles/trajectory"


class LayoutError(Exception):
    pass


def text(value):
    """An HDF5 string (fixed or variable length, bytes or str) as str."""
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.bytes_):
        return bytes(value).decode("utf-8")
    return str(value)


def require(condition, message):
    if not condition:
        raise LayoutError(message)


def element_value(group, name, frame):
    """An H5MD element: a time-dependent group (value[frame]) or a time-independent dataset."""
    require(name in group, "missing %s/%s" % (group.name, name))
    item = group[name]
    if isinstance(item, h5py.Group):
        require("value" in item, "%s is a group without value" % item.name)
        require("step" in item, "%s is time-dependent but has no step" % item.name)
        value = item["value"]
        require(value.shape[0] > 0, "%s/value holds no frame" % item.name)
        if isinstance(item["step"], h5py.Dataset) and item["step"].shape not in ((),):
            require(item["step"].shape[0] == value.shape[0],
                    "%s: step has %d entries for %d frames" % (item.name, item["step"].shape[0], value.shape[0]))
        return np.asarray(value[frame]), True
    return np.asarray(item[()]), False


def check_layout(f):
    require("h5md" in f, "no /h5md group (not an H5MD file)")
    h5md = f["h5md"]
    require("version" in h5md.attrs, "/h5md has no version attribute")
    version = [int(v) for v in np.atleast_1d(h5md.attrs["version"])]
    require(version == [1, 1], "/h5md version is %s, expected [1, 1]" % version)
    require("author" in h5md and "name" in h5md["author"].attrs, "/h5md/author has no name attribute")
    require("creator" in h5md, "/h5md has no creator group")
    for key in ("name", "version"):
        require(key in h5md["creator"].attrs, "/h5md/creator has no %s attribute" % key)
    require(PARTICLES in f, "no /%s group" % PARTICLES)
    trajectory = f[PARTICLES]
    require("box" in trajectory, "no /%s/box group" % PARTICLES)
    box = trajectory["box"]
    require(int(box.attrs.get("dimension", -1)) == 3, "box dimension is not 3")
    boundary = [text(b) for b in np.atleast_1d(box.attrs.get("boundary", []))]
    require(boundary == ["periodic"] * 3, "box boundary is %s, expected periodic x3" % boundary)
    require("position" in trajectory and isinstance(trajectory["position"], h5py.Group),
            "no time-dependent /%s/position group" % PARTICLES)
    for key in ("step", "value"):
        require(key in trajectory["position"], "/%s/position has no %s" % (PARTICLES, key))
    require("radius" in trajectory, "no /%s/radius" % PARTICLES)


def box_edges(trajectory, frame):
    edges, _ = element_value(trajectory["box"], "edges", frame)
    edges = np.asarray(edges, dtype=float)
    if edges.shape == (3, 3):
        require(np.all(edges == np.diag(np.diag(edges))), "triclinic boxes are not supported")
        edges = np.diag(edges).copy()
    require(edges.shape == (3,), "box edges have shape %s, expected (3,) or (3, 3)" % (edges.shape,))
    require(np.all(np.isfinite(edges)) and np.all(edges > 0), "box edges %s are not positive" % edges)
    return edges


def length_unit(trajectory):
    """The H5MD `unit` of positions, else of the radii or the box (resos writes it on these two:
    docs/outputs.md, "Units"); "" if none."""
    edges = trajectory["box/edges"]
    for item in (trajectory["position/value"], trajectory["radius"], edges["value"] if isinstance(edges, h5py.Group) else edges):
        if "unit" in item.attrs:
            return text(item.attrs["unit"])
    return ""


def per_particle(trajectory, name, frame, n, dtype):
    if name not in trajectory:
        return None
    value, _ = element_value(trajectory, name, frame)
    value = np.asarray(value, dtype=dtype).reshape(-1)
    require(value.shape == (n,), "%s has %d entries for %d spheres" % (name, value.size, n))
    return value


def overlaps_of(pos, r, box, i, j):
    d = pos[j] - pos[i]
    d -= box * np.round(d / box)  # minimum image
    dist = np.sqrt(np.einsum("ij,ij->i", d, d))
    return 1.0 - dist / (r[i] + r[j])


def max_overlap_brute(pos, r, box, block_elements=4_000_000):
    """Every pair i < j, in blocks of rows."""
    n = len(r)
    best, pair = 0.0, None
    rows = max(1, block_elements // max(n, 1))
    for a in range(0, n - 1, rows):
        b = min(n - 1, a + rows)
        i = np.arange(a, b)
        # pairs (i, j) with j > i: for the block, j runs over [a + 1, n) masked by j > i.
        jj = np.arange(a + 1, n)
        ii, jj = np.meshgrid(i, jj, indexing="ij")
        mask = jj > ii
        ii, jj = ii[mask], jj[mask]
        if ii.size == 0:
            continue
        ov = overlaps_of(pos, r, box, ii, jj)
        k = int(np.argmax(ov))
        if ov[k] > best:
            best, pair = float(ov[k]), (int(ii[k]), int(jj[k]))
    return best, pair


def max_overlap_grid(pos, r, box, members=None, chunk=200_000):
    """Pairs among `members` (default all) through a periodic cell grid whose cells are at least
    the largest contact distance 2 R_max: every overlapping pair lies in the same or adjacent
    cells. Returns None when the grid would have fewer than 3 cells per axis."""
    idx = np.arange(len(r)) if members is None else np.asarray(members)
    n = len(idx)
    if n < 2:
        return 0.0, None
    p, rr = pos[idx], r[idx]
    reach = 2.0 * float(rr.max())
    ncell = np.maximum(np.floor(box / reach).astype(np.int64), 1)
    if np.any(ncell < 3):
        return None
    wrapped = p - box * np.floor(p / box)
    cell = np.minimum(np.floor(wrapped / (box / ncell)).astype(np.int64), ncell - 1)
    cid = (cell[:, 0] * ncell[1] + cell[:, 1]) * ncell[2] + cell[:, 2]
    order = np.argsort(cid, kind="stable")
    count = np.bincount(cid, minlength=int(ncell.prod()))
    start = np.concatenate(([0], np.cumsum(count)[:-1]))
    best, pair = 0.0, None
    offsets = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)]
    for lo in range(0, n, chunk):
        i = np.arange(lo, min(n, lo + chunk))
        for off in offsets:
            nc = (cell[i] + np.asarray(off)) % ncell
            ncid = (nc[:, 0] * ncell[1] + nc[:, 1]) * ncell[2] + nc[:, 2]
            cnt = count[ncid]
            total = int(cnt.sum())
            if total == 0:
                continue
            ii = np.repeat(i, cnt)
            first = np.repeat(start[ncid], cnt)
            within = np.arange(total) - np.repeat(np.cumsum(cnt) - cnt, cnt)
            jj = order[first + within]
            keep = jj > ii  # each unordered pair once, no self pairs
            ii, jj = ii[keep], jj[keep]
            if ii.size == 0:
                continue
            ov = overlaps_of(p, rr, box, ii, jj)
            k = int(np.argmax(ov))
            if ov[k] > best:
                best, pair = float(ov[k]), (int(idx[ii[k]]), int(idx[jj[k]]))
    return best, pair


def max_overlap_large_vs_all(pos, r, box, large, block_elements=4_000_000):
    """Every pair with at least one sphere in `large` (brute force over the few large ones)."""
    n = len(r)
    is_large = np.zeros(n, dtype=bool)
    is_large[large] = True
    best, pair = 0.0, None
    rows = max(1, block_elements // n)
    everyone = np.arange(n)
    for a in range(0, len(large), rows):
        block = np.asarray(large[a:a + rows])
        ii = np.repeat(block, n)
        jj = np.tile(everyone, len(block))
        # a large-large pair once (j > i), a large-small pair always
        keep = (jj != ii) & (~is_large[jj] | (jj > ii))
        ii, jj = ii[keep], jj[keep]
        if ii.size == 0:
            continue
        ov = overlaps_of(pos, r, box, ii, jj)
        k = int(np.argmax(ov))
        if ov[k] > best:
            best, pair = float(ov[k]), (int(min(ii[k], jj[k])), int(max(ii[k], jj[k])))
    return best, pair


def max_overlap(pos, r, box, brute_force_limit):
    """Largest relative overlap and its pair, and how pairs were found."""
    n = len(r)
    if n <= brute_force_limit:
        return max_overlap_brute(pos, r, box) + ("brute force",)
    cut = 2.0 * float(np.quantile(r, 0.99))
    if float(r.max()) > cut:
        # Wide size range: a grid sized by the largest sphere would hold thousands of small ones
        # per cell. Grid the spheres up to twice the 99th-percentile radius, check the few larger
        # ones against all.
        large = np.flatnonzero(r > cut)
        if len(large) <= 5000:
            small_found = max_overlap_grid(pos, r, box, members=np.flatnonzero(r <= cut))
            if small_found is not None:
                large_found = max_overlap_large_vs_all(pos, r, box, large)
                return max(small_found, large_found, key=lambda t: t[0]) + ("cell grid + large spheres",)
    found = max_overlap_grid(pos, r, box)
    if found is not None:
        return found + ("cell grid",)
    return max_overlap_brute(pos, r, box) + ("brute force",)


def check_xdmf(h5_path, f, n):
    """Validates the sidecar, if there is one: XML, N points, dataset references that exist."""
    xdmf = os.path.splitext(h5_path)[0] + ".xdmf"
    if not os.path.exists(xdmf):
        return "missing"
    try:
        root = ET.parse(xdmf).getroot()
    except ET.ParseError as exc:
        raise LayoutError("%s is not valid XML: %s" % (xdmf, exc))
    topology = root.find("./Domain/Grid/Topology")
    require(topology is not None and topology.get("TopologyType") == "Polyvertex",
            "%s: no Polyvertex topology" % xdmf)
    require(int(topology.get("NumberOfElements", -1)) == n, "%s: topology is not %d points" % (xdmf, n))
    referenced = []
    for item in root.iter("DataItem"):
        if item.get("Format") == "HDF":
            name, _, dataset = (item.text or "").strip().partition(":")
            require(name == os.path.basename(h5_path), "%s references %s, not %s" % (xdmf, name, os.path.basename(h5_path)))
            require(dataset in f, "%s references %s, which the file lacks" % (xdmf, dataset))
            dims = tuple(int(v) for v in item.get("Dimensions", "").split())
            require(dims == f[dataset].shape, "%s: %s has Dimensions %s, the dataset %s" % (xdmf, dataset, dims, f[dataset].shape))
            referenced.append(dataset)
    for needed in ("position/value", "radius"):
        require("/%s/%s" % (PARTICLES, needed) in referenced, "%s does not reference /%s/%s" % (xdmf, PARTICLES, needed))
    return "ok"


def analyse(path, frame, brute_force_limit):
    try:
        f = h5py.File(path, "r")
    except (OSError, IOError) as exc:
        raise LayoutError("cannot open %s: %s" % (path, exc))
    with f:
        check_layout(f)
        trajectory = f[PARTICLES]
        pos, _ = element_value(trajectory, "position", frame)
        pos = np.asarray(pos, dtype=float)
        require(pos.ndim == 2 and pos.shape[1] == 3, "position/value frame has shape %s, expected (N, 3)" % (pos.shape,))
        n = pos.shape[0]
        require(n > 0, "no spheres")
        require(np.all(np.isfinite(pos)), "non-finite positions")
        r = per_particle(trajectory, "radius", frame, n, float)
        require(np.all(np.isfinite(r)) and np.all(r > 0), "radii must be positive")
        active = per_particle(trajectory, "active", frame, n, np.int64)
        fraction = per_particle(trajectory, "fraction", frame, n, np.int64)
        if active is not None:
            require(np.all((active == 0) | (active == 1)), "active holds values other than 0 and 1")
        box = box_edges(trajectory, frame)
        unit = length_unit(trajectory)
        xdmf = check_xdmf(path, f, n)

    volume = float(np.prod(box))
    sphere_volume = 4.0 / 3.0 * math.pi * r ** 3
    is_active = np.ones(n, dtype=bool) if active is None else active.astype(bool)
    v_active = float(sphere_volume[is_active].sum())
    v_boundary = float(sphere_volume[~is_active].sum())
    overlap, pair, search = max_overlap(pos, r, box, brute_force_limit)
    d_max = 2.0 * float(r.max())
    # The minimum image finds every contact only while R_i + R_j < L/2 (docs/engine.md, "Errors").
    min_image_valid = bool(d_max < 0.5 * float(box.min()))
    if not min_image_valid:
        sys.stderr.write("check_snapshot: warning: d_max = %g >= L/2 = %g: overlaps with further images are not seen\n"
                         % (d_max, 0.5 * box.min()))
    cube = bool(np.all(box == box[0]))
    result = {
        "n": int(n),
        "box_length": float(box[0]) if cube else None,
        "packing_density": (v_active + v_boundary) / volume,
        "max_relative_overlap": max(0.0, overlap),
        "n_active": int(is_active.sum()),
        "n_boundary": int(n - is_active.sum()),
        "packing_density_active": v_active / volume,
        "local_density": v_active / (volume - v_boundary) if volume > v_boundary else None,
        "max_overlap_pair": list(pair) if pair is not None and overlap > 0 else None,
        "d_max_over_L": d_max / float(box.max()),
        "minimum_image_valid": min_image_valid,
        "pair_search": search,
        "fractions": sorted(int(v) for v in np.unique(fraction)) if fraction is not None else None,
        "frame": int(frame),
        "unit": unit,
        "xdmf": xdmf,
    }
    if not cube:
        result["box_edges"] = [float(v) for v in box]
    return result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("snapshot", help="snapshot file (.h5) written by resos")
    parser.add_argument("--frame", type=int, default=-1, help="frame index (default: the last)")
    parser.add_argument("--max-overlap", type=float, default=None,
                        help="exit with status 1 if the max relative overlap exceeds this")
    parser.add_argument("--brute-force-limit", type=int, default=2000,
                        help="use brute force up to this many spheres, a cell grid above (default 2000;"
                             " both find every overlapping pair)")
    parser.add_argument("--diameters", metavar="FILE", default=None,
                        help="also write the spheres' diameters, one per line, to FILE (for"
                             " `bench_engine --dist file:FILE`: the same sample packed alone)")
    args = parser.parse_args(argv)
    try:
        result = analyse(args.snapshot, args.frame, args.brute_force_limit)
    except LayoutError as exc:
        sys.stderr.write("check_snapshot: error: %s: %s\n" % (args.snapshot, exc))
        return 2
    except (KeyError, ValueError, IndexError, OSError) as exc:
        sys.stderr.write("check_snapshot: error: %s: unreadable snapshot: %s\n" % (args.snapshot, exc))
        return 2
    print(json.dumps(result, indent=2))
    if args.diameters:
        with h5py.File(args.snapshot, "r") as f:
            r = per_particle(f[PARTICLES], "radius", args.frame, result["n"], float)
        tmp = "%s.tmp%d" % (args.diameters, os.getpid())
        np.savetxt(tmp, 2.0 * r, fmt="%.17g")
        os.replace(tmp, args.diameters)
    if args.max_overlap is not None and result["max_relative_overlap"] > args.max_overlap:
        sys.stderr.write("check_snapshot: max relative overlap %.3g exceeds %.3g\n"
                         % (result["max_relative_overlap"], args.max_overlap))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
