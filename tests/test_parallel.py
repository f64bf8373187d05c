"""reference_shading.parallel: chunks cover the range exactly once; errors surface; order-free results."""
import numpy as np
import pytest

from reference_shading import parallel
from reference_shading.memory import keep_freed_memory
from reference_shading.shading.common import gather_rows


@pytest.mark.parametrize("n,chunk", [(0, 4), (1, 4), (10, 3), (12, 4), (5, 100)])
def test_spans_cover_the_range_once(n, chunk):
    s = parallel.spans(n, chunk)
    covered = [i for a, b in s for i in range(a, b)]
    assert covered == list(range(n))
    assert all(b - a <= chunk for a, b in s)


@pytest.mark.parametrize("n,threads,max_chunk,min_chunk,parts", [
    (100, 2, 1000, 10, 2),      # two threads: two pieces although one would fit
    (100, 2, 30, 10, 4),        # ceil(100/30) = 4 pieces, already a multiple of 2
    (100, 2, 40, 10, 4),        # ceil(100/40) = 3 -> 4 (a multiple of the threads)
    (15, 2, 1000, 10, 1),       # too small to split
    (0, 2, 10, 1, 0),
    (7, 4, 1000, 1, 4)])
def test_balanced_spans(n, threads, max_chunk, min_chunk, parts):
    s = parallel.balanced_spans(n, threads, max_chunk, min_chunk)
    assert len(s) == parts and [i for a, b in s for i in range(a, b)] == list(range(n))
    if s:
        sizes = [b - a for a, b in s]
        assert max(sizes) - min(sizes) <= 1 and max(sizes) <= max(max_chunk, 1)


@pytest.mark.parametrize("n,chunk,parts", [
    (40_000, 32_768, 1),        # 1.22 chunks: one piece, no 7k remainder paying a whole call
    (50_000, 32_768, 2),        # 1.53 chunks: two of 25k
    (100, 30, 3), (1, 30, 1), (0, 30, 0)])
def test_nearest_spans(n, chunk, parts):
    s = parallel.nearest_spans(n, chunk)
    assert len(s) == parts and [i for a, b in s for i in range(a, b)] == list(range(n))
    if s:
        sizes = [b - a for a, b in s]
        assert max(sizes) - min(sizes) <= 1


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_run_fills_every_piece_and_reraises(threads):
    out = np.zeros(1000, int)

    def fill(a, b):
        out[a:b] = np.arange(a, b) * 2

    parallel.run(fill, parallel.spans(1000, 64), threads)
    np.testing.assert_array_equal(out, np.arange(1000) * 2)

    def fail(a, b):
        if a == 128:
            raise ValueError("piece 128")

    with pytest.raises(ValueError, match="piece 128"):
        parallel.run(fail, parallel.spans(1000, 64), threads)


def test_gather_rows_is_take_in_column_major_layout():
    table = np.arange(12.0).reshape(4, 3)
    idx = np.array([3, 0, 0, 2])
    got = gather_rows(table, idx)
    np.testing.assert_array_equal(got, [[9, 10, 11], [0, 1, 2], [0, 1, 2], [6, 7, 8]])
    assert got.flags.f_contiguous
    np.testing.assert_array_equal(gather_rows(np.array([5, 6, 7]), np.array([2, 0, 0])), [7, 5, 5])


def test_keep_freed_memory_is_idempotent():
    first = keep_freed_memory()
    assert isinstance(first, bool) and keep_freed_memory() is first
