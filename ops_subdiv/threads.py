"""One shared thread pool for the engine's independent work (numpy and stdlib only).

numpy releases the GIL inside its large kernels (fancy indexing, ``take``,
``bincount`` with weights, ufunc arithmetic, sorting: measured by
``benchmarks/probe_gil.py``), so plain Python threads run them side by side on
several cores, with no compiled code.  The engine uses them for the row blocks
of one stencil table (:meth:`.stencils.StencilTable.apply`).  Each block is
worked out by the same operations, in the same order, as in one thread, so the
results are bit-identical whatever the thread count.

:func:`max_threads` is the number of threads a step may use, by default every
core (``os.cpu_count()``); :func:`set_max_threads` caps it (the add-on's
"Threads" preference).  Work started from inside a pool thread runs in that
thread, one block after another: a pool thread never waits for the pool, so
nothing can deadlock.
"""

import os
import threading
from concurrent.futures import Future, ThreadPoolExecutor

_lock = threading.Lock()
_state = {"max": None, "pool": None, "size": 0}
_local = threading.local()


def cpu_count():
    """int: the cores of this machine (at least 1)."""
    return os.cpu_count() or 1


def max_threads():
    """int: how many threads a step may use (:func:`set_max_threads`; by default
    every core)."""
    n = _state["max"]
    return cpu_count() if n is None else n


def set_max_threads(n):
    """Cap the threads the engine uses.

    Parameters
    ----------
    n : int or None
        1 works in the calling thread alone; 0 or None: every core
        (``os.cpu_count()``).  More than the cores is allowed (the tests use it).

    Raises
    ------
    ValueError
        For a negative ``n``.
    """
    if n is not None and int(n) < 0:
        raise ValueError(f"the thread count must be 0 (every core) or more; got {n}")
    with _lock:
        _state["max"] = None if not n else int(n)


def in_pool_thread():
    """bool: whether the calling thread is one of the pool's."""
    return getattr(_local, "worker", False)


def _mark_worker():
    _local.worker = True


def pool():
    """The shared :class:`~concurrent.futures.ThreadPoolExecutor`, of
    :func:`max_threads` workers (made anew when the count changed)."""
    size = max_threads()
    with _lock:
        if _state["pool"] is None or _state["size"] != size:
            old = _state["pool"]
            _state["pool"] = ThreadPoolExecutor(
                max_workers=size, thread_name_prefix="subdivision_shading",
                initializer=_mark_worker)
            _state["size"] = size
            if old is not None:
                old.shutdown(wait=False)  # its running work finishes; its threads then end
        return _state["pool"]


def threads_for(work, grain):
    """How many threads pay for ``work`` units, each thread needing ``grain`` of them.

    Parameters
    ----------
    work : int
        E.g. a table's entries.
    grain : int
        The least work per thread for threads to pay (measured:
        :data:`.stencils.MIN_ENTRIES_PER_THREAD`).

    Returns
    -------
    int
        1 to :func:`max_threads`; 1 inside a pool thread.
    """
    return 1 if in_pool_thread() else blocks_for(work, grain)


def blocks_for(work, grain):
    """How many blocks to cut ``work`` units into for :func:`threads_for` threads,
    also inside a pool thread (which works them itself, but lays them out for
    the threads of a later call).

    Returns
    -------
    int
        1 to :func:`max_threads`.
    """
    return max(1, min(max_threads(), int(work) // max(1, int(grain))))


def run(fn, items):
    """``[fn(item) for item in items]``, the calls side by side on the pool.

    One item, :func:`max_threads` of 1, or a call from inside a pool thread:
    the calls run here, in order.  Otherwise every item but the first is
    offered to the pool and the calling thread works through the items too,
    taking any that no pool thread has started: it never waits for an item
    that is still queued (behind other work of the pool), only for items being
    worked on.  The first exception raised by a call is raised here, after
    every call has ended.

    Parameters
    ----------
    fn : callable
    items : sequence

    Returns
    -------
    list
        The results, in the order of ``items``.
    """
    items = list(items)
    if len(items) <= 1 or max_threads() == 1 or in_pool_thread():
        return [fn(item) for item in items]
    n = len(items)
    results, errors = [None] * n, [None] * n
    taken = [False] * n
    done = [threading.Event() for _ in range(n)]
    lock = threading.Lock()

    def take(i):
        with lock:
            if taken[i]:
                return False
            taken[i] = True
            return True

    def work(i):
        try:
            results[i] = fn(items[i])
        except BaseException as e:  # noqa: BLE001 - raised by the caller, below
            errors[i] = e
        finally:
            done[i].set()

    def offered(i):
        if take(i):
            work(i)

    executor = pool()
    for i in range(1, n):
        executor.submit(offered, i)
    _local.worker = True  # the calling thread works as a pool thread would
    try:
        for i in range(n):
            if take(i):
                work(i)
    finally:
        _local.worker = False
    for event in done:
        event.wait()
    for error in errors:
        if error is not None:
            raise error
    return results


def run_sized(fn, items, work, grain):
    """:func:`run` when ``work`` pays for more than one thread (:func:`threads_for`),
    else ``[fn(item) for item in items]`` here, in order.

    Parameters
    ----------
    fn : callable
    items : sequence
    work, grain : int
        As for :func:`threads_for`, e.g. the entries the calls go through and
        :data:`.stencils.MIN_ENTRIES_PER_THREAD`.

    Returns
    -------
    list
        The results, in the order of ``items``.
    """
    if threads_for(work, grain) <= 1:
        return [fn(item) for item in items]
    return run(fn, items)


def start(fn):
    """Begin ``fn()`` on the pool and return at once, for work the caller collects later
    (e.g. a hash of arrays, computed while the calling thread writes them: hashlib lets
    go of the interpreter lock).  ``fn`` must not touch what the caller changes meanwhile,
    nor call Blender.

    With :func:`max_threads` of 1, or from inside a pool thread, ``fn`` runs here and now.

    Returns
    -------
    concurrent.futures.Future
        Its ``result()`` waits for ``fn`` and gives its value, or raises what it raised.
    """
    if max_threads() == 1 or in_pool_thread():
        done = Future()
        try:
            done.set_result(fn())
        except BaseException as e:  # noqa: BLE001 - raised by result(), as the pool's are
            done.set_exception(e)
        return done
    return pool().submit(fn)


def run_blocks(fn, bounds):
    """``fn(start, stop)`` for every block ``bounds[i]:bounds[i + 1]``, side by side.

    Parameters
    ----------
    fn : callable
        Called with each block's ``(start, stop)``.
    bounds : sequence of int
        Ascending block boundaries, the first block starting at ``bounds[0]``.

    Returns
    -------
    list
        ``fn``'s results, block by block.
    """
    return run(lambda block: fn(*block), list(zip(bounds[:-1], bounds[1:])))


def even_bounds(n, parts):
    """Boundaries of ``parts`` blocks of ``range(n)`` as even as can be.

    Returns
    -------
    list of int
        ``parts + 1`` ascending values from 0 to ``n``.
    """
    parts = max(1, int(parts))
    return [n * i // parts for i in range(parts + 1)]


__all__ = ["max_threads", "set_max_threads", "cpu_count", "pool", "run", "run_sized", "run_blocks",
           "start", "threads_for", "blocks_for", "even_bounds", "in_pool_thread"]
