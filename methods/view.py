"""Orthographic views and the image plane.

LaMar, Hamann & Joy (1999), Section 4 and Figs. 3-4: rays are parallel, normal to the image
plane I. A :class:`View` is a rotation (yaw, pitch, roll, degrees) and an image size.

Frames (all vectors are stored in (z, y, x)-like order, matching array axes):

* **world**: S index times ``Volume.world_scale`` (S voxel units, see :mod:`methods.volume`).
* **camera**: axes (depth, down, right). At rotation 0 they are world (z, y, x), so the view looks
  along +z with image rows along +y and columns along +x. ``camera_to_world`` is the rotation
  ``Ry(yaw) Rx(pitch) Rz(roll)`` (intrinsic, about the image's vertical, horizontal and viewing
  axes in that order), built with :class:`scipy.spatial.transform.Rotation`.
* **eye** (for normals and shading): x right, y up, z toward the viewer (OpenGL eye space).

Pixel mapping (:class:`ImagePlane`): the image frames S's bounding sphere, centred on S's centre,
so framing does not change with rotation. With radius ``R`` and ``px = 2 R / (zoom max(W, H))``,
pixel (row r, column c) is the ray through camera (down, right) =
``((r + 0.5 - H/2) px, (c + 0.5 - W/2) px)``. The image plane sits at camera depth ``-R``;
depth is measured from it, along the view direction, in S voxel units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from isobench.methods.errors import InputError
from isobench.methods.volume import Volume

MAX_IMAGE_SIDE = 16384


@dataclass(frozen=True)
class View:
    """An orthographic view: rotation in degrees and image size in pixels."""

    yaw: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0
    width: int = 256
    height: int = 256
    zoom: float = 1.0

    def __post_init__(self):
        for name in ("yaw", "pitch", "roll", "zoom"):
            v = getattr(self, name)
            if not np.isfinite(v):
                raise InputError(f"view {name}: expected a finite number, got {v!r}")
        for name in ("width", "height"):
            v = getattr(self, name)
            if int(v) != v or not 1 <= v <= MAX_IMAGE_SIDE:
                raise InputError(f"view {name}: expected an integer in 1..{MAX_IMAGE_SIDE}, "
                                 f"got {v!r}")
        if self.zoom <= 0:
            raise InputError(f"view zoom: expected a positive number, got {self.zoom!r}")

    @property
    def camera_to_world(self) -> np.ndarray:
        """3x3 rotation taking camera (depth, down, right) vectors to world (z, y, x)."""
        from scipy.spatial.transform import Rotation  # here: scipy takes ~1 s to import
        r_xyz = Rotation.from_euler("YXZ", [self.yaw, self.pitch, self.roll],
                                    degrees=True).as_matrix()
        return r_xyz[::-1, ::-1].copy()

    def rotated(self, d_yaw=0.0, d_pitch=0.0, d_roll=0.0) -> View:
        return View(self.yaw + d_yaw, self.pitch + d_pitch, self.roll + d_roll,
                    self.width, self.height, self.zoom)


@dataclass(frozen=True)
class ImagePlane:
    """The pixel rays of a :class:`View` of a particular :class:`Volume` (see module doc)."""

    view: View
    center: np.ndarray        # world (z, y, x) of S's centre
    radius: float             # bounding-sphere radius of S, world units
    pixel_size: float         # world units per pixel
    camera_to_world: np.ndarray

    @classmethod
    def of(cls, volume: Volume, view: View) -> ImagePlane:
        ext = (np.asarray(volume.shape, dtype=np.float64) - 1.0) * volume.world_scale
        radius = 0.5 * float(np.linalg.norm(ext))
        px = 2.0 * radius / (view.zoom * max(view.width, view.height))
        return cls(view, 0.5 * ext, radius, px, view.camera_to_world)

    def pixel_camera(self) -> tuple[np.ndarray, np.ndarray]:
        """Camera (down, right) coordinates of the pixel centres: rows (H,) and columns (W,)."""
        v = self.view
        down = (np.arange(v.height) + 0.5 - v.height / 2.0) * self.pixel_size
        right = (np.arange(v.width) + 0.5 - v.width / 2.0) * self.pixel_size
        return down, right

    def rays_world(self) -> tuple[np.ndarray, np.ndarray]:
        """Ray origins on the image plane, (H, W, 3) world (z, y, x), and the unit direction."""
        down, right = self.pixel_camera()
        cam = np.empty((self.view.height, self.view.width, 3))
        cam[..., 0] = -self.radius
        cam[..., 1] = down[:, None]
        cam[..., 2] = right[None, :]
        origins = self.center + cam @ self.camera_to_world.T
        return origins, self.camera_to_world[:, 0].copy()

    def world_to_eye(self, vectors_world: np.ndarray) -> np.ndarray:
        """Rotate world (z, y, x) vectors (..., 3) to eye (x right, y up, z toward viewer)."""
        cam = vectors_world @ self.camera_to_world  # (depth, down, right)
        return np.stack([cam[..., 2], -cam[..., 1], -cam[..., 0]], axis=-1)


def parse_triplet(text: str, what: str = "rotate") -> tuple[float, float, float]:
    """Parse ``"YAW,PITCH,ROLL"`` into three finite floats, or raise :class:`InputError`."""
    parts = str(text).split(",")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(np.isfinite(x) for x in vals):
        raise InputError(f"{what}: expected three numbers YAW,PITCH,ROLL (degrees), got {text!r}")
    return vals


def parse_size(text: str, what: str = "size") -> tuple[int, int]:
    """Parse ``"W"`` or ``"WxH"`` into positive integers (width, height)."""
    parts = str(text).lower().split("x")
    try:
        vals = [int(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) == 1:
        vals = vals * 2
    if len(vals) != 2 or not all(1 <= v <= MAX_IMAGE_SIDE for v in vals):
        raise InputError(f"{what}: expected W or WxH with positive integers up to "
                         f"{MAX_IMAGE_SIDE}, got {text!r}")
    return vals[0], vals[1]
