#!/usr/bin/python3
"""A cut through a resos snapshot (H5MD, docs/outputs.md): the circles where the spheres cross a
plane normal to one axis, at their true radius in that plane, periodic images included, coloured
by fraction or by active/boundary sphere, with the box edges drawn. `resos plot FILE.h5` runs it.

  snapshot_plot.py FILE.h5 -o OUT.png|OUT.svg [--axis x|y|z] [--position P] [--colour fraction|active]

P is the plane's place along the axis as a share of the box edge L (0 <= P < 1, default 0.5).
Each circle is a matplotlib patch with gid "cut-<sphere>-<image>", so an SVG names every cut.
Exit status: 0 written; 2 bad input (one line on stderr, nothing written).
"""

import argparse
import math
import os
import sys

AXES = {"x": 0, "y": 1, "z": 2}


class InputError(Exception):
    pass


def text(value):
    """An HDF5 string (variable-length str or fixed-length bytes) as str."""
    if isinstance(value, bytes):
        return value.decode("utf-8")
    return str(value)


def read_snapshot(path):
    import h5py
    import numpy as np
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise InputError("cannot open %s as HDF5: %s" % (path, exc))
    with f:
        try:
            t = f["particles/trajectory"]
            s = {
                "position": np.asarray(t["position/value"][0], dtype=float),
                "radius": np.asarray(t["radius"][()], dtype=float),
                "active": np.asarray(t["active"][()]).astype(bool) if "active" in t else None,
                "fraction": np.asarray(t["fraction"][()]).astype(int) if "fraction" in t else None,
                "box": float(t["box/edges/value"][0][0]),
                "unit": text(t["radius"].attrs.get("unit", "")),
            }
        except KeyError as exc:
            raise InputError("%s is not a resos snapshot (H5MD, docs/outputs.md): %s" % (path, exc))
        parameters = f["parameters"] if "parameters" in f else {}
        s["parameters"] = {k: (text(v[()]) if v.dtype.kind in "SOU" else float(v[()])) for k, v in parameters.items()}
    n = len(s["radius"])
    if s["position"].shape != (n, 3):
        raise InputError("%s: position/value holds %s values for %d radii" % (path, s["position"].shape, n))
    return s


def sphere_cuts(position, radius, box, axis, plane):
    """The circles (sphere i, centre u, v, radius rho) where spheres and their periodic images
    cross the plane coordinate[axis] = plane, kept where they reach into the square [0, L)^2."""
    import numpy as np
    u_axis, v_axis = [a for a in range(3) if a != axis]
    offset = position[:, axis] - plane
    offset -= box * np.round(offset / box)  # nearest image along the normal
    crossing = np.flatnonzero(np.abs(offset) < radius)
    rho = np.sqrt(radius[crossing] ** 2 - offset[crossing] ** 2)
    u = np.mod(position[crossing, u_axis], box)
    v = np.mod(position[crossing, v_axis], box)
    cuts = []
    for image_u, shift_u in enumerate((0.0, -box, box)):
        for image_v, shift_v in enumerate((0.0, -box, box)):
            cu, cv = u + shift_u, v + shift_v
            # distance from the centre to the square
            du = np.maximum(np.maximum(-cu, cu - box), 0.0)
            dv = np.maximum(np.maximum(-cv, cv - box), 0.0)
            keep = du * du + dv * dv < rho * rho
            image = 3 * image_u + image_v  # 0: the sphere's own place in the square
            for k in np.flatnonzero(keep):
                cuts.append((int(crossing[k]), image, float(cu[k]), float(cv[k]), float(rho[k])))
    return cuts


def headline(s, path):
    """What the picture shows: mixture, N, packing density, fraction."""
    p = s["parameters"]
    mixture = p.get("mixture_name") or p.get("mixture") or os.path.basename(path)
    phi = p.get("packing_density")
    if phi is None:
        phi = float((4.0 / 3.0 * math.pi * s["radius"] ** 3).sum()) / s["box"] ** 3
    fraction = "fraction %d" % int(p["fraction"]) if "fraction" in p else "whole PSD"
    return "%s: N = %d, \u03c6 = %.4f, %s" % (mixture, len(s["radius"]), phi, fraction)


def title_of(s, path, axis_name, position):
    unit = (" " + s["unit"]) if s["unit"] else ""
    return ("%s\ncut %s = %.4g%s (%.2f L), L = %.4g%s"
            % (headline(s, path), axis_name, position * s["box"], unit, position, s["box"], unit))


def colours_of(s, cuts, colour):
    """One colour per cut and the legend's (label, colour) pairs."""
    import matplotlib
    if colour == "active":
        active = s["active"] if s["active"] is not None else [True] * len(s["radius"])
        scheme = {True: ("active", "#1f77b4"), False: ("boundary", "#ff7f0e")}
        chosen = [scheme[bool(active[c[0]])] for c in cuts]
    else:
        fraction = s["fraction"] if s["fraction"] is not None else [0] * len(s["radius"])
        ids = sorted(set(int(f) for f in fraction))
        palette = matplotlib.colormaps["tab10" if len(ids) <= 10 else "tab20"]
        scheme = {f: ("fraction %d" % f, palette(k % palette.N)) for k, f in enumerate(ids)}
        chosen = [scheme[int(fraction[c[0]])] for c in cuts]
    return [c for _, c in chosen], sorted(set(chosen), key=lambda lc: lc[0])


def draw(s, path, out, axis_name, position, colour):
    import matplotlib
    matplotlib.use("Agg")
    matplotlib.rcParams["svg.fonttype"] = "none"  # SVG text stays text (searchable)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Patch, Rectangle
    axis = AXES[axis_name]
    box = s["box"]
    cuts = sphere_cuts(s["position"], s["radius"], box, axis, position * box)
    face, legend = colours_of(s, cuts, colour)
    fig, ax = plt.subplots(figsize=(7, 7.6))
    for (i, image, u, v, rho), c in zip(cuts, face):
        ax.add_patch(Circle((u, v), rho, facecolor=c, edgecolor="black", linewidth=0.3, gid="cut-%d-%d" % (i, image)))
    ax.add_patch(Rectangle((0, 0), box, box, fill=False, edgecolor="black", linewidth=1.2, gid="box-edges"))
    ax.set_xlim(0, box)
    ax.set_ylim(0, box)
    ax.set_aspect("equal")
    u_name, v_name = [a for a in "xyz" if a != axis_name]
    unit = " (%s)" % s["unit"] if s["unit"] else ""
    ax.set_xlabel(u_name + unit)
    ax.set_ylabel(v_name + unit)
    ax.set_title(title_of(s, path, axis_name, position), fontsize=10)
    ax.legend(handles=[Patch(facecolor=c, edgecolor="black", label=l) for l, c in legend],
              loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    root, ext = os.path.splitext(out)
    tmp = "%s.tmp%d%s" % (root, os.getpid(), ext)  # same folder, renamed into place
    try:
        fig.savefig(tmp, format=ext[1:].lower(), dpi=150, bbox_inches="tight")
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return len(cuts)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("snapshot")
    parser.add_argument("-o", "--output", required=True)
    parser.add_argument("--axis", choices=sorted(AXES), default="z")
    parser.add_argument("--position", type=float, default=0.5)
    parser.add_argument("--colour", choices=("fraction", "active"), default="fraction")
    args = parser.parse_args(argv)
    try:
        if not 0.0 <= args.position < 1.0:
            raise InputError("--position %g: give a share of the box edge, 0 <= P < 1" % args.position)
        if os.path.splitext(args.output)[1].lower() not in (".png", ".svg"):
            raise InputError("-o %s: the picture is .png or .svg" % args.output)
        if not os.path.isfile(args.snapshot):
            raise InputError("%s: no such file" % args.snapshot)
        s = read_snapshot(args.snapshot)
        count = draw(s, args.snapshot, args.output, args.axis, args.position, args.colour)
    except InputError as exc:
        sys.stderr.write("snapshot_plot: error: %s\n" % exc)
        return 2
    except ImportError as exc:
        sys.stderr.write("snapshot_plot: error: %s (install python3-h5py python3-matplotlib)\n" % exc)
        return 2
    except OSError as exc:
        sys.stderr.write("snapshot_plot: error: cannot write %s: %s\n" % (args.output, exc))
        return 2
    print("%s: %d sphere cuts" % (args.output, count))
    return 0


if __name__ == "__main__":
    sys.exit(main())
