"""Independent work over contiguous chunks of N items, on a shared thread pool.

embreex releases the GIL, so the rays of a visibility query (and the numpy work on each chunk's
hits, which then overlaps the other thread's ray casting) split across threads. Shading does not
use the pool: on chunks of its size numpy's GIL-held gaps make two threads slower than one. Every
item is independent, so results do not depend on the number of threads or on the chunking.
"""
from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

_pools: dict[int, ThreadPoolExecutor] = {}
_lock = threading.Lock()


def _pool(threads: int) -> ThreadPoolExecutor:
    with _lock:
        pool = _pools.get(threads)
        if pool is None:
            pool = _pools[threads] = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="reference_shading")
        return pool


def spans(n: int, chunk: int) -> list[tuple[int, int]]:
    """[(start, stop), ...] covering range(n) in pieces of `chunk` items (the last may be shorter)."""
    chunk = max(1, int(chunk))
    return [(a, min(a + chunk, n)) for a in range(0, n, chunk)]


def nearest_spans(n: int, chunk: int) -> list[tuple[int, int]]:
    """range(n) in round(n / chunk) near-equal pieces (at least one): each between 2/3 and 3/2 of
    `chunk` items (or all n when n < 1.5 chunk), so that no piece is a small remainder that pays a
    whole piece's fixed cost."""
    parts = max(1, int(round(n / max(1, int(chunk)))))
    bounds = [n * i // parts for i in range(parts + 1)]
    return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def balanced_spans(n: int, threads: int, max_chunk: int, min_chunk: int = 4096) -> list[tuple[int, int]]:
    """range(n) in near-equal pieces of at most max_chunk items, as many as a multiple of `threads`
    (so that no thread is left with a short last piece), fewer when pieces would hold < min_chunk."""
    threads = max(1, int(threads))
    parts = -(-n // max(1, int(max_chunk)))              # ceil: pieces no larger than max_chunk
    parts = -(-parts // threads) * threads               # a multiple of the threads
    parts = max(1, min(parts, n // max(1, int(min_chunk))))
    bounds = [n * i // parts for i in range(parts + 1)]
    return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def run(fn, pieces: list[tuple[int, int]], threads: int) -> None:
    """fn(start, stop) for every piece: inline for one thread or one piece, else on the pool;
    the first exception raised by a piece is re-raised here after every piece has finished."""
    if threads <= 1 or len(pieces) <= 1:
        for a, b in pieces:
            fn(a, b)
        return
    futures = [_pool(int(threads)).submit(fn, a, b) for a, b in pieces]
    for f in futures:
        f.exception()
    for f in futures:
        f.result()
