#!/usr/bin/python3
"""A 3D view of a resos snapshot drawn by ParaView: the spheres as glyphs scaled by their radius,
read through the XDMF sidecar, coloured by fraction or by active/boundary sphere, the box outline
drawn, saved as PNG. `resos plot FILE.h5 --render` runs it.

  render_packing.py FILE.h5 -o OUT.png [--colour fraction|active]

Run with /usr/bin/python3, it reads the title from the snapshot and runs itself again under
ParaView's pvbatch, under `xvfb-run -a -s "-noreset ..."` when there is no DISPLAY.
Exit status: 0 written; 2 bad input or ParaView missing (one line on stderr, nothing written).
"""

import argparse
import json
import os
import shutil
import subprocess
import sys

# -noreset: Xvfb resets when its last client leaves, and pvbatch, which connects twice, then fails
# now and then with "bad X server connection".
XVFB_SERVER = "-noreset -screen 0 1280x1024x24"


def fail(message):
    sys.stderr.write("render_packing: error: %s\n" % message)
    return 2


# tab10's first colours, as plot/snapshot_plot.py uses them
PALETTE = [(0.122, 0.467, 0.706), (1.0, 0.498, 0.055), (0.173, 0.627, 0.173), (0.839, 0.153, 0.157),
           (0.58, 0.404, 0.741), (0.549, 0.337, 0.294), (0.89, 0.467, 0.761), (0.498, 0.498, 0.498),
           (0.737, 0.741, 0.133), (0.09, 0.745, 0.812)]


def categories_of(s, colour):
    """(value, label) of each colour: active/boundary, or the fraction ids present."""
    if colour == "active":
        return [(1, "active"), (0, "boundary")]
    ids = sorted(set(int(f) for f in s["fraction"])) if s["fraction"] is not None else [0]
    return [(f, "fraction %d" % f) for f in ids]


def render(xdmf, out, colour, title, box, categories):
    """Runs inside pvbatch: the glyph pipeline and the screenshot."""
    from paraview import simple as pv
    reader = pv.Xdmf3ReaderS(FileName=[xdmf])
    reader.UpdatePipeline()
    n = reader.GetDataInformation().GetNumberOfPoints()
    glyph = pv.Glyph(Input=reader, GlyphType="Sphere")
    glyph.OrientationArray = ["POINTS", "No orientation array"]
    glyph.ScaleArray = ["POINTS", "radius"]
    glyph.ScaleFactor = 2.0  # the sphere glyph has diameter 1
    glyph.GlyphMode = "All Points"
    resolution = 16 if n <= 20000 else 8
    glyph.GlyphType.ThetaResolution = resolution
    glyph.GlyphType.PhiResolution = resolution
    view = pv.GetActiveViewOrCreate("RenderView")
    view.ViewSize = [1000, 1000]
    view.OrientationAxesVisibility = 0
    view.Background = [1.0, 1.0, 1.0]
    view.UseColorPaletteForBackground = 0
    shown = pv.Show(glyph, view)
    pv.ColorBy(shown, ("POINTS", colour))
    lut = pv.GetColorTransferFunction(colour)  # one colour per value: categories, not a ramp
    lut.InterpretValuesAsCategories = 1
    lut.Annotations = [str(v) if k % 2 == 0 else v for k, v in enumerate(x for pair in categories for x in pair)]
    lut.IndexedColors = [c for k in range(len(categories)) for c in PALETTE[k % len(PALETTE)]]
    shown.SetScalarBarVisibility(view, True)
    bar = pv.GetScalarBar(lut, view)
    bar.Title = ""
    bar.ComponentTitle = ""
    bar.LabelColor = [0.0, 0.0, 0.0]
    outline = pv.Box(XLength=box, YLength=box, ZLength=box, Center=[box / 2] * 3)
    edges = pv.Show(outline, view)
    edges.SetRepresentationType("Outline")
    edges.AmbientColor = edges.DiffuseColor = [0.0, 0.0, 0.0]
    label = pv.Text(Text=title)
    written = pv.Show(label, view)
    written.FontSize = 18
    written.Color = [0.0, 0.0, 0.0]
    written.WindowLocation = "Upper Center"
    view.CameraPosition = [2.6 * box, 1.9 * box, 1.6 * box]
    view.CameraFocalPoint = [box / 2] * 3
    view.CameraViewUp = [0.0, 0.0, 1.0]
    view.ResetCamera()
    pv.SaveScreenshot(out, view, ImageResolution=[1000, 1000])


def launch(args):
    """Runs under /usr/bin/python3: checks, the title, then pvbatch on a temporary PNG."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import snapshot_plot
    if os.path.splitext(args.output)[1].lower() != ".png":
        return fail("-o %s: --render writes a .png" % args.output)
    if not os.path.isfile(args.snapshot):
        return fail("%s: no such file" % args.snapshot)
    xdmf = os.path.splitext(os.path.abspath(args.snapshot))[0] + ".xdmf"
    if not os.path.isfile(xdmf):
        return fail("%s: its XDMF sidecar %s is missing (ParaView reads the snapshot through it)" % (args.snapshot, xdmf))
    try:
        s = snapshot_plot.read_snapshot(args.snapshot)
    except snapshot_plot.InputError as exc:
        return fail(str(exc))
    pvbatch = shutil.which("pvbatch")
    if pvbatch is None:
        return fail("--render needs ParaView's pvbatch, which is not installed (Debian: apt install paraview python3-paraview)")
    command = [pvbatch, os.path.abspath(__file__), "--inside-pvbatch"]
    if not os.environ.get("DISPLAY"):
        xvfb = shutil.which("xvfb-run")
        if xvfb is None:
            return fail("--render without a display needs xvfb-run (Debian: apt install xvfb xauth)")
        command = [xvfb, "-a", "-s", XVFB_SERVER] + command
    title = snapshot_plot.headline(s, args.snapshot).replace("\u03c6", "phi")  # ParaView's font has no phi
    root = os.path.splitext(os.path.abspath(args.output))[0]
    tmp = "%s.tmp%d.png" % (root, os.getpid())  # same folder, renamed into place
    command += [xdmf, "-o", tmp, "--colour", args.colour, "--title", title, "--box", repr(s["box"]),
                "--categories", json.dumps(categories_of(s, args.colour))]
    try:
        done = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if done.returncode != 0 or not os.path.isfile(tmp):
            last = [line for line in done.stdout.splitlines() if line.strip()][-1:] or ["no output"]
            return fail("pvbatch failed (status %d): %s" % (done.returncode, last[0].strip()))
        os.replace(tmp, args.output)
    except OSError as exc:
        return fail("cannot write %s: %s" % (args.output, exc))
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    print("%s: %d spheres rendered" % (args.output, len(s["radius"])))
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("snapshot", help="FILE.h5 (FILE.xdmf beside it); inside pvbatch: the .xdmf")
    parser.add_argument("-o", "--output", required=True)
    parser.add_argument("--colour", choices=("fraction", "active"), default="fraction")
    parser.add_argument("--inside-pvbatch", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--title", default="", help=argparse.SUPPRESS)
    parser.add_argument("--box", type=float, default=1.0, help=argparse.SUPPRESS)
    parser.add_argument("--categories", default="[]", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.inside_pvbatch:
        render(args.snapshot, args.output, args.colour, args.title, args.box, json.loads(args.categories))
        return 0
    return launch(args)


if __name__ == "__main__":
    status = main()
    if status != 0:  # not inside pvbatch: sys.exit there breaks ParaView's teardown (GLXBadContext)
        sys.exit(status)
