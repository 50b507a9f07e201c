#!/usr/bin/python3
"""ParaView opens the XDMF sidecar of a resos snapshot without errors: the snippet of
docs/outputs.md ("### ParaView") runs under `xvfb-run -a pvbatch`, logs no error (no "Cannot find
DataItem element"), finds the N points with the radius range of the HDF5 file and saves a PNG;
`resos plot FILE.h5 --render` writes its PNG. Usage: test_paraview.py RESOS_BINARY"""

import json
import os
import shutil

import h5py
import numpy as np

import support
from support import check

REPORT = """
import json
info = reader.GetDataInformation()
print("REPORT " + json.dumps({"points": info.GetNumberOfPoints(),
                              "radius": list(reader.PointData["radius"].GetRange()),
                              "arrays": sorted(reader.PointData.keys())}))
"""


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    check(head[:8] == b"\x89PNG\r\n\x1a\n", "%s is not a PNG" % path)
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def pvbatch(script):
    command = [shutil.which("pvbatch"), script]
    if not os.environ.get("DISPLAY"):
        command = [shutil.which("xvfb-run"), "-a", "-s", "-noreset -screen 0 1280x1024x24"] + command  # as docs/outputs.md says
    return support.run(command)


def test(resos, folder):
    h5 = support.pack_snapshot(resos, folder, "lognormal_0.2.toml", n=1500)
    with h5py.File(h5, "r") as f:
        r = f["particles/trajectory/radius"][()]
    snippet = support.doc_snippet("### ParaView")
    picture = os.path.join(folder, "packing.png")
    script = os.path.join(folder, "open.py")
    with open(script, "w") as f:
        f.write(snippet.replace('"packing.xdmf"', repr(os.path.splitext(h5)[0] + ".xdmf")).replace('"packing.png"', repr(picture)))
        f.write(REPORT)
    status, out, err = pvbatch(script)
    log = out + err
    check(status == 0, "pvbatch failed (%d): %s" % (status, log[-2000:]))
    check("Cannot find DataItem" not in log, "ParaView logs: Cannot find DataItem element")
    check("ERR|" not in log and "ERROR" not in log, "ParaView logs an error: %s" % log[-2000:])
    lines = [l for l in out.splitlines() if l.startswith("REPORT ")]
    check(len(lines) == 1, "no report from pvbatch: %s" % log[-2000:])
    got = json.loads(lines[0][len("REPORT "):])
    check(got["points"] == len(r), "ParaView reads %d points, the file has %d" % (got["points"], len(r)))
    check(np.allclose(got["radius"], [r.min(), r.max()], rtol=1e-12), "radius range %s, the file's [%g, %g]" % (got["radius"], r.min(), r.max()))
    check(got["arrays"] == ["active", "fraction", "radius"], "point arrays %s" % got["arrays"])
    check(png_size(picture)[0] > 0, "the snippet wrote no picture")

    rendered = os.path.join(folder, "render.png")
    status, out, err = support.run([resos, "plot", h5, "--render", "-o", rendered, "--colour", "active"])
    check(status == 0, "resos plot --render failed (%d): %s" % (status, err))
    check(png_size(rendered) == (1000, 1000), "render.png is %s, expected 1000 x 1000" % (png_size(rendered),))
    check(sorted(os.listdir(folder)).count("render.png") == 1 and not any(".tmp" in n for n in os.listdir(folder)),
          "temporaries left: %s" % os.listdir(folder))
    status, _, err = support.run([resos, "plot", h5, "--render", "-o", os.path.join(folder, "render.svg")])
    check(status != 0 and "png" in err and not os.path.exists(os.path.join(folder, "render.svg")), "--render to .svg: %d %s" % (status, err))


if __name__ == "__main__":
    support.main(test)
