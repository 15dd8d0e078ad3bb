"""Which numpy kernels release the GIL: two threads against the same work twice in a row.

For every kernel the engine's stencil apply and topology use, the same call is
timed twice in a row on one thread, then once on each of two threads started
together; the speed-up is ``serial / threaded`` (2.0: the GIL is released and
the work runs side by side; 1.0 or less: it is held, or the kernel is bound by
memory bandwidth, which two cores share).  Each thread writes its own output.
The best of ``--repeats`` rounds is kept, for serial and threaded alike, since
other work on the machine only ever slows a round down.

Run it with the numpy you mean to build on, e.g.::

    .venv/bin/python benchmarks/probe_gil.py            # bpy 5.3's numpy
    .venv-42/bin/python benchmarks/probe_gil.py         # bpy 4.2's numpy

With ``--apply`` it measures the engine's own threaded step instead: one
stencil table applied to (n, 3) values (``StencilTable.apply``) in one thread
and in row blocks on 2 threads, for tables of 10k to 4.7M entries (synthetic
ones shaped like a Catmull-Clark level: each row's entries spread over the
table, columns near the row).  That is what ``MIN_ENTRIES_PER_THREAD`` in
``ops_subdiv/stencils.py`` is read from.

Prints a Markdown table.  Speed is measured here only; tests never time anything.
"""

import argparse
import os
import sys
import threading
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def kernels(n):
    """``name -> (make, run)``: ``make()`` builds one thread's inputs and output,
    ``run(state)`` does the work once."""
    rng = np.random.default_rng(0)
    n_src = n // 4                                   # a coarse level's values
    x = rng.random(n_src)
    idx = rng.integers(0, n_src, n, dtype=np.int64)  # a table's columns
    rows = np.sort(rng.integers(0, n // 4, n, dtype=np.int64))  # its rows, ascending
    rows_shuffled = rows.copy()
    rng.shuffle(rows_shuffled)
    starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    w = rng.random(n)
    keys = rng.integers(0, n, n, dtype=np.int64)     # e.g. an edge key per half-edge
    a3 = rng.random((n // 3, 3))
    m33 = rng.random((3, 3))

    def own(shape, dtype=np.float64):
        return lambda: {"out": np.empty(shape, dtype)}

    table = {
        "fancy x[idx]": (own(0), lambda s: x[idx]),
        "np.take(x, idx)": (own(0), lambda s: np.take(x, idx)),
        "np.take(x, idx, out, mode=clip)": (
            own(n), lambda s: np.take(x, idx, out=s["out"], mode="clip")),
        "np.take(x, idx, out, mode=wrap)": (
            own(n), lambda s: np.take(x, idx, out=s["out"], mode="wrap")),
        "x[idx] (int32 idx)": (own(0), lambda s, i=idx.astype(np.int32): x[i]),
        "np.add.reduceat(v, starts)": (own(0), lambda s: np.add.reduceat(w, starts)),
        "np.bincount(rows, w) sorted rows": (
            own(0), lambda s: np.bincount(rows, weights=w, minlength=n // 4)),
        "np.bincount(rows, w) shuffled rows": (
            own(0), lambda s: np.bincount(rows_shuffled, weights=w, minlength=n // 4)),
        "np.bincount(rows) no weights": (
            own(0), lambda s: np.bincount(rows, minlength=n // 4)),
        "np.add.at(out, rows, w)": (
            lambda: {"out": np.zeros(n // 4)}, lambda s: np.add.at(s["out"], rows, w)),
        "np.argsort(keys)": (own(0), lambda s: np.argsort(keys)),
        "np.argsort(keys, stable)": (own(0), lambda s: np.argsort(keys, kind="stable")),
        "np.sort(keys)": (own(0), lambda s: np.sort(keys)),
        "np.multiply(a, b)": (own(0), lambda s: np.multiply(w, w)),
        "np.multiply(a, b, out)": (own(n), lambda s: np.multiply(w, w, out=s["out"])),
        "a * b in place (own a)": (
            lambda: {"out": w.copy()}, lambda s: s["out"].__imul__(w)),
        "np.cumsum(a)": (own(0), lambda s: np.cumsum(w)),
        "np.einsum('ij,ij->i') (n,3)": (own(0), lambda s: np.einsum("ij,ij->i", a3, a3)),
        "matmul (n,3) @ (3,3)": (own(0), lambda s: a3 @ m33),
        "np.cross (n,3)": (own(0), lambda s: np.cross(a3, a3[::-1])),
        "np.sqrt (n,3)": (own(0), lambda s: np.sqrt(a3)),
        "column of a C-order (n,3), copied": (own(0), lambda s: np.ascontiguousarray(a3[:, 1])),
    }
    return table


def measure(make, run, repeats):
    """Best serial (two calls on one thread) and threaded (one call on each of two)."""
    states = [make(), make()]
    run(states[0])  # warm: first touch of the outputs and of any cache
    run(states[1])
    best_serial = best_threaded = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        run(states[0])
        run(states[1])
        best_serial = min(best_serial, time.perf_counter() - start)

        barrier = threading.Barrier(3)

        def work(i):
            barrier.wait()
            run(states[i])

        threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
        for t in threads:
            t.start()
        barrier.wait()
        start = time.perf_counter()
        for t in threads:
            t.join()
        best_threaded = min(best_threaded, time.perf_counter() - start)
    return best_serial, best_threaded


def synthetic_table(nnz, seed=0):
    """A table of about ``nnz`` entries shaped like a Catmull-Clark level's: 6 entries
    a row on average, in rule groups (so a row's entries lie far apart), columns near
    the row."""
    from ops_subdiv.stencils import StencilBuilder  # this checkout's engine

    rng = np.random.default_rng(seed)
    n_rows = max(1, nnz // 6)
    n_cols = max(1, n_rows // 4)
    b = StencilBuilder(n_rows, n_cols)
    base = np.arange(n_rows) // 4
    for _ in range(6):  # six groups, each giving every row one entry
        b.add(np.arange(n_rows), np.clip(base + rng.integers(-30, 30, n_rows), 0, n_cols - 1),
              rng.random(n_rows))
    return b


def probe_apply(repeats, sizes):
    """Best times of ``StencilTable.apply`` on (n, 3) values, 1 thread and 2."""
    from ops_subdiv import stencils, threads
    from ops_subdiv.stencils import table_from_pieces

    print("| table entries | 1 thread (ms) | 2 threads, row blocks (ms) | speed-up | "
          "laying out 2 blocks (ms) | concatenating (ms) |")
    print("|---|---|---|---|---|---|")
    for nnz in sizes:
        b = synthetic_table(nnz)
        pieces = (b._rows, b._cols, b._weights, b.n_rows, b.n_cols)
        plain = table_from_pieces(*pieces, parts=1)
        laid = table_from_pieces(*pieces, parts=2)
        x = np.asfortranarray(np.random.default_rng(1).random((plain.n_cols, 3)))
        one = two = lay = cat = float("inf")
        saved = stencils.MIN_ENTRIES_PER_THREAD
        stencils.MIN_ENTRIES_PER_THREAD = 1
        try:
            for _ in range(repeats):
                threads.set_max_threads(1)
                start = time.perf_counter()
                plain.apply(x)
                one = min(one, time.perf_counter() - start)
                start = time.perf_counter()
                table_from_pieces(*pieces, parts=1)
                cat = min(cat, time.perf_counter() - start)
                threads.set_max_threads(2)
                start = time.perf_counter()
                laid.apply(x)
                two = min(two, time.perf_counter() - start)
                start = time.perf_counter()
                table_from_pieces(*pieces, parts=2)
                lay = min(lay, time.perf_counter() - start)
        finally:
            stencils.MIN_ENTRIES_PER_THREAD = saved
            threads.set_max_threads(None)
        print(f"| {plain.nnz:,} | {one * 1e3:.2f} | {two * 1e3:.2f} | {one / two:.2f}x | "
              f"{lay * 1e3:.2f} | {cat * 1e3:.2f} |", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=4_000_000, help="elements per call")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--only", default="", help="run the kernels whose name holds this")
    ap.add_argument("--apply", action="store_true",
                    help="time the engine's threaded StencilTable.apply instead")
    args = ap.parse_args()
    load = os.getloadavg()
    if args.apply:
        print(f"numpy {np.__version__}, {os.cpu_count()} CPUs, best of {args.repeats}; "
              f"load average before: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
        print()
        probe_apply(args.repeats, [10_000, 30_000, 60_000, 100_000, 200_000, 400_000,
                                   1_000_000, 4_700_000])
        load = os.getloadavg()
        print()
        print(f"load average after: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
        return
    print(f"numpy {np.__version__}, {os.cpu_count()} CPUs, {args.size:,} elements, "
          f"best of {args.repeats}; load average before: "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print()
    print("| kernel | twice in a row (ms) | two threads (ms) | speed-up |")
    print("|---|---|---|---|")
    for name, (make, run) in kernels(args.size).items():
        if args.only and args.only not in name:
            continue
        serial, threaded = measure(make, run, args.repeats)
        print(f"| {name} | {serial * 1e3:.1f} | {threaded * 1e3:.1f} | "
              f"{serial / threaded:.2f}x |", flush=True)
    load = os.getloadavg()
    print()
    print(f"load average after: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


if __name__ == "__main__":
    main()
