"""The study's peak memory (bench.study.tasks, "Peak memory"): tracemalloc's peak above the
level at entry, with a block left untraced (the mesh's Embree commit)."""

import numpy as np

from isobench.bench.study.tasks import _PeakMemory

MIB = 2**20


def test_peak_counts_what_the_block_allocates():
    with _PeakMemory() as pm:
        a = np.ones(8 * MIB, np.uint8)
        del a
        b = np.ones(2 * MIB, np.uint8)
    assert 8.0 <= pm.peak_mb < 8.5
    del b


def test_an_untraced_block_counts_what_was_held_and_not_what_it_allocates():
    with _PeakMemory() as pm:
        held = np.ones(6 * MIB, np.uint8)
        with pm.untraced():
            big = np.ones(32 * MIB, np.uint8)        # not traced
            del big
        after = np.ones(4 * MIB, np.uint8)            # on top of the 6 MiB still held
    assert 10.0 <= pm.peak_mb < 10.5
    del held, after


def test_the_peak_before_an_untraced_block_is_kept():
    with _PeakMemory() as pm:
        a = np.ones(12 * MIB, np.uint8)
        del a
        with pm.untraced():
            pass
        b = np.ones(1 * MIB, np.uint8)
    assert 12.0 <= pm.peak_mb < 12.5
    del b



def test_the_mesh_rows_peak_holds_its_arrays_with_the_commit_untraced():
    """The mesh row's measure (bench.study.tasks.task_frames, pass 0): meshing traced, the
    Embree commit not, then a trace; the peak holds at least marching cubes' float64
    vertices and normals and the int32 triangles, which stay held over the commit."""
    from isobench.bench.study.mesh_peers import skimage_mesh
    from isobench.bench.volumes.phantoms import get_phantom
    from isobench.methods.view import View
    ph = get_phantom("torus")
    vol = ph.volume((24, 24, 24))
    with _PeakMemory() as pm:
        mesh = skimage_mesh(vol, ph.default_iso, 2, commit=False)
        with pm.untraced():
            mesh.commit()
        hits = mesh.trace(View(20, 30, 0, 64, 48))
    held = (mesh.vertices.nbytes + mesh.normals.nbytes + mesh.triangles.nbytes) / MIB
    assert hits.mask.any() and held > 0.05 and pm.peak_mb >= held
