"""Huge pages for numpy's arrays: left on, but off for the largest runs (numpy and stdlib only).

On Linux, numpy asks the kernel for transparent huge pages (``madvise``) for
every array of 4 MiB and more.  glibc's ``malloc`` keeps a freed block for
reuse only below its mmap threshold, which grows with use up to 32 MiB on
64-bit machines: every larger array is a fresh mapping, unmapped when freed,
so each one faults in new pages.  Where the kernel compacts memory to find
huge pages for such faults (its default THP ``defrag`` setting, ``madvise``,
does this for numpy's arrays), a run whose per-corner float64 arrays pass
32 MiB stalls at random: Catmull-Clark's Suzanne level 6 (8M corners) took
1.66-3.96 s a run (median 2.19-2.41 s, the first run 3.2-4.6 s) with huge
pages and 1.71-1.91 s (median 1.79-1.83 s, first 1.86-1.89 s) without, in
bpy 5.3 on this project's machine.  Below the threshold the blocks are
reused and huge pages pay: Suzanne level 5 (2M corners) took a median
0.39 s with them and 0.42-0.46 s without.  So :func:`pages_for` turns numpy's
advice off for the runs above it (Loop's Spot level 4, 4.5M corners, was the
same either way) and puts it back after.

Elsewhere than Linux numpy gives no such advice, and turning it off changes
nothing.  A numpy without the switch (it is numpy's own, private) is left
as it is.
"""

import contextlib

import numpy as np

#: The largest mmap threshold of glibc's malloc on 64-bit machines
#: (``DEFAULT_MMAP_THRESHOLD_MAX``): larger arrays are fresh mappings each time.
REUSED_BYTES = 32 * 2**20

#: Bytes of the largest per-corner arrays a run makes, per output corner (float64).
BYTES_PER_CORNER = 8


def _switch():
    """numpy's ``_set_madvise_hugepage`` (numpy 2: ``numpy._core``, 1.x: ``numpy.core``),
    or None."""
    for name in ("_core", "core"):
        module = getattr(getattr(np, name, None), "multiarray", None)
        switch = getattr(module, "_set_madvise_hugepage", None)
        if switch is not None:
            return switch
    return None


def fresh_mappings(n_corners):
    """bool: whether a run making ``n_corners`` output corners has per-corner arrays
    that glibc maps afresh each time (more than :data:`REUSED_BYTES`)."""
    return int(n_corners) * BYTES_PER_CORNER > REUSED_BYTES


@contextlib.contextmanager
def pages_for(n_corners):
    """numpy's huge-page advice off inside, for a run of more than 4M output corners
    (:func:`fresh_mappings`); on or off as it was afterwards, also after an error.

    Nested uses keep the outermost setting's restore: an inner one that finds the
    advice off leaves it off.
    """
    switch = _switch() if fresh_mappings(n_corners) else None
    if switch is None:
        yield
        return
    before = switch(False)
    try:
        yield
    finally:
        switch(before)


__all__ = ["pages_for", "fresh_mappings", "REUSED_BYTES"]
