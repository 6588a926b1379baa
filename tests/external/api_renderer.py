"""An external renderer for the tests: isobench's own Python API, in a separate process.

Usage: python api_renderer.py VOLUME_NPY ISO CAMERAS OUT RESAMPLE TRACE

It reads the inputs isobench writes for an external method (bench.study.external) and renders every
frame with ``isobench.methods.render.render``, so its frames must equal the built-in method's to the
last bit.
"""

import json
import sys
import time
from pathlib import Path

import numpy as np

from isobench.bench.imageio import write_exr
from isobench.methods.render import render
from isobench.methods.view import View
from isobench.methods.volume import make_volume


def main(npy, iso, cameras, out, resample, trace):
    cams = json.loads(Path(cameras).read_text())
    vol = make_volume(np.load(npy), cams["volume"]["spacing"], name="external")
    times = []
    for i, f in enumerate(cams["frames"]):
        view = View(*f["rotate"], width=f["width"], height=f["height"], zoom=f["zoom"])
        t0 = time.perf_counter()
        r = render(vol, float(iso), view, resample, trace)
        times.append(time.perf_counter() - t0)
        write_exr(Path(out) / cams["frame_file"].format(i), r.rgb, r.hits)
    (Path(out) / "timings.json").write_text(json.dumps({"frame_s": times}))


if __name__ == "__main__":
    main(*sys.argv[1:7])
