"""The peers isobench's resamplers are measured against, on the same T grid.

* VTK's ``vtkImageReslice`` (linear and cubic; VTK's cubic mode is the Catmull-Rom scheme,
  DESIGN.md "Anchors"). VTK is the optional ``bench`` extra: :func:`vtk_available` tells.
* scipy's ``ndimage.affine_transform`` (order 1 is trilinear; order 3 is a cubic B-spline with
  prefiltering, a different scheme, timed for reference).

Each function takes S (z, y, x), the 4x4 ``t_to_s`` affine of a :class:`methods.tgrid.TGrid`,
T's shape (k, j, i) and a background value, and returns T's values (k, j, i) float32.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def vtk_available() -> bool:
    try:
        import vtk  # noqa: F401
    except ImportError:
        return False
    return True


def vtk_reslicer(values, t_to_s, shape, background, mode="cubic", threads=2):
    """A callable that resamples T from S with one ``vtkImageReslice`` (interpolation ``mode``
    "linear" or "cubic") and returns T's values; each call re-executes the same filter, which
    reuses its output array (as a VTK pipeline rendering frame after frame does)."""
    import vtk
    from vtk.util import numpy_support

    src = np.ascontiguousarray(values, dtype=np.float32)
    nz, ny, nx = src.shape
    img = vtk.vtkImageData()
    img.SetDimensions(nx, ny, nz)
    img.GetPointData().SetScalars(numpy_support.numpy_to_vtk(src.ravel(), deep=True))
    # output index (i, j, k) -> input index (x, y, z): reverse both ends of t_to_s
    m = np.eye(4)
    m[:3, :3] = t_to_s[:3, :3][::-1, ::-1]
    m[:3, 3] = t_to_s[:3, 3][::-1]
    axes = vtk.vtkMatrix4x4()
    for r in range(4):
        for c in range(4):
            axes.SetElement(r, c, m[r, c])
    reslice = vtk.vtkImageReslice()
    reslice.SetInputData(img)
    reslice.SetResliceAxes(axes)
    reslice.SetOutputSpacing(1, 1, 1)
    reslice.SetOutputOrigin(0, 0, 0)
    nk, nj, ni = shape
    reslice.SetOutputExtent(0, ni - 1, 0, nj - 1, 0, nk - 1)
    reslice.SetBackgroundLevel(float(background))
    reslice.BorderOff()          # no half-voxel extension: outside [0, n-1] is background
    reslice.SetNumberOfThreads(threads)
    if mode == "cubic":
        reslice.SetInterpolationModeToCubic()
    else:
        reslice.SetInterpolationModeToLinear()

    def run():
        reslice.Modified()
        reslice.Update()
        out = numpy_support.vtk_to_numpy(reslice.GetOutput().GetPointData().GetScalars())
        return out.reshape(nk, nj, ni)

    return run


def vtk_reslice(values, t_to_s, shape, background, mode="cubic", threads=2):
    """T from S with ``vtkImageReslice`` (interpolation ``mode`` "linear" or "cubic")."""
    return vtk_reslicer(values, t_to_s, shape, background, mode, threads)()


def scipy_affine(values, t_to_s, shape, background, order=1):
    """T from S with ``scipy.ndimage.affine_transform`` (spline ``order`` 1 or 3)."""
    return ndimage.affine_transform(np.asarray(values, np.float32), t_to_s[:3, :3],
                                    offset=t_to_s[:3, 3], output_shape=tuple(shape),
                                    order=order, mode="constant", cval=float(background),
                                    prefilter=order > 1, output=np.float32)
