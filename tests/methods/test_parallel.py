"""The scanline job queue (methods.parallel): every row exactly once, on any thread count."""

import numba as nb
import numpy as np
import pytest

from isobench.methods import parallel


@nb.njit(nogil=True, cache=True)
def _count(r0, r1, hits):
    for r in range(r0, r1):
        hits[r] += 1


@pytest.mark.parametrize("threads", [1, 2, 3])
@pytest.mark.parametrize("n_rows,chunk", [(0, None), (1, None), (7, 2), (513, 2), (64, 64),
                                          (100, None), (5, 100)])
def test_every_row_once(threads, n_rows, chunk):
    saved = parallel.threads()
    parallel.set_threads(threads)
    try:
        hits = np.zeros(n_rows, np.int64)
        parallel.run_rows(_count, n_rows, hits, chunk=chunk)
        assert np.all(hits == 1)
    finally:
        parallel.set_threads(saved)


def test_a_failing_chunk_raises():
    def kernel(r0, r1, bad):
        if r0 <= bad < r1:
            raise ValueError(f"row {bad}")
    with pytest.raises(ValueError, match="row 37"):
        parallel.run_rows(kernel, 100, 37, chunk=3)
