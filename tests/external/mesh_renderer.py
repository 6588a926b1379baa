"""An external renderer for the tests, written the plain way a user would: scikit-image's
marching cubes (its own normals) and an Embree trace, writing depth and normals to EXR with
OpenImageIO. It uses nothing of isobench's but the camera file's documented fields.

Usage: python mesh_renderer.py VOLUME_NPY ISO CAMERAS OUT
"""

import json
import sys
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh
from skimage.measure import marching_cubes


def main(npy, iso, cameras, out):
    cams = json.loads(Path(cameras).read_text())
    values = np.load(npy).astype(np.float32)
    scale = cams["volume"]["world_scale"]
    verts, faces, normals, _ = marching_cubes(values, level=float(iso), spacing=scale)
    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, verts.astype(np.float32), faces.astype(np.int32))
    for i, f in enumerate(cams["frames"]):
        h, w = f["height"], f["width"]
        r, c = np.mgrid[0:h, 0:w]
        o = (np.asarray(f["origin"]) + r[..., None] * np.asarray(f["row_step"])
             + c[..., None] * np.asarray(f["col_step"])).reshape(-1, 3)
        d = np.asarray(f["direction"])
        res = scene.run(o.astype(np.float32), np.tile(d, (len(o), 1)).astype(np.float32),
                        output=1)
        prim = res["primID"]
        hit = prim >= 0
        z = np.where(hit, res["tfar"], np.inf).astype(np.float32)
        # vertex normals at the hit, barycentric weights (1 - u - v, u, v)
        tri = faces[np.where(hit, prim, 0)]
        u, v = res["u"][:, None], res["v"][:, None]
        n = (1 - u - v) * normals[tri[:, 0]] + u * normals[tri[:, 1]] + v * normals[tri[:, 2]]
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
        right = np.asarray(f["col_step"]) / np.linalg.norm(f["col_step"])
        down = np.asarray(f["row_step"]) / np.linalg.norm(f["row_step"])
        eye = np.stack([n @ right, -(n @ down), -(n @ d)], axis=1)
        eye *= np.where(eye[:, 2:] < 0, -1.0, 1.0)
        eye[~hit] = 0.0
        planes = np.concatenate([z[:, None], eye], axis=1).reshape(h, w, 4).astype(np.float32)
        spec = oiio.ImageSpec(w, h, 4, oiio.FLOAT)
        spec.channelnames = ("Z", "N.X", "N.Y", "N.Z")
        img = oiio.ImageOutput.create(str(Path(out) / f"frame_{i:04d}.exr"))
        img.open(str(Path(out) / f"frame_{i:04d}.exr"), spec)
        img.write_image(planes)
        img.close()


if __name__ == "__main__":
    main(*sys.argv[1:5])
