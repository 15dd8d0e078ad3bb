"""Stencil tables: one subdivision level as a sparse linear map.

Every refined vertex is an affine combination of coarse vertices.  A
:class:`StencilTable` stores those combinations as (row, column, weight)
entries, is built once from the topology, and is then applied to positions,
normals, blend weights or any other per-vertex quantity.  This is the paper's
central observation (Alexa & Boubekeur 2008, §3): normals go through the same
masks as positions.

The entries are kept in the order the schemes produce them (rows grouped by
rule, mostly ascending), and a row may hold the same column more than once:
applying the table sums per row with :func:`numpy.bincount`, which needs no
sorting, so building a level costs only the concatenation of its rule groups.

A large table is applied by several threads (:mod:`.threads`), each summing
the rows of one block.  For that its entries are laid out block after block
(:func:`table_from_pieces`, on the first threaded apply, then kept), each
row's entries keeping their order: a row's sum is then formed by the same
operations in the same order as in one thread, and the result is
bit-identical whatever the thread count.
"""

import threading

import numpy as np

from . import threads
from .topology import INDEX, LEVEL_INDEX

#: The least entries per thread for threads to pay in :meth:`StencilTable.apply`:
#: below it a table is applied in one thread.  Measured on a 2-core machine
#: (``benchmarks/probe_gil.py --apply``, an (n, 3) apply): two threads lose below
#: about 150k entries (0.75x at 100k), win 1.2x at 200k, 1.4x at 1M, 1.5x at 4.7M.
MIN_ENTRIES_PER_THREAD = 100_000

#: Every this many entries, one row is sampled to place the row blocks'
#: boundaries so that the blocks hold about as many entries (a prime, so that no
#: rule group's period aliases with it).
_SAMPLE_STRIDE = 61

#: Items (corners, face-varying vertices) per block of the passes that go over the
#: corners block by block: whole faces of 3 or 4 corners, few enough for a block's
#: temporaries to stay in the cache (fresh memory is slow to touch).
CORNER_BLOCK = 12 * 4096

#: Up to this many blocks, the layout finds each block's entries by a search of
#: their labels (one pass each), above it by one stable sort of the labels.
_FEW_BLOCKS = 6

_scratch = threading.local()
#: every thread's dict of work arrays, so that :func:`release_scratch` frees the
#: pool threads' too
_all_scratch = []
_scratch_lock = threading.Lock()


def _buffers():
    """This thread's dict of work arrays (registered on first use)."""
    buffers = getattr(_scratch, "buffers", None)
    if buffers is None:
        buffers = _scratch.buffers = {}
        with _scratch_lock:
            _all_scratch.append(buffers)
    return buffers


def scratch(size, dtype=np.float64, slot=0):
    """A work array of ``size`` entries, reused from call to call.

    Applying a table needs one temporary as long as the table; on a large
    mesh, allocating (and first touching) a fresh one per column and level
    costs about as much as the multiplication it holds.  The array grows as
    needed and is kept (per thread, dtype and ``slot``: float64 values, or
    INDEX rows; a second slot for a second temporary at once) until
    :func:`release_scratch`.  Its contents are garbage.
    """
    buffers = _buffers()
    name = (np.dtype(dtype).str, slot)
    buffer = buffers.get(name)
    if buffer is None or buffer.size < size:
        buffers[name] = None  # the old one freed before the new one is made
        buffer = buffers[name] = np.empty(max(size, 1), dtype=dtype)
    return buffer[:size]


def release_scratch():
    """Free the work arrays of :func:`scratch`, of every thread (e.g. after a run).

    A thread still working keeps the array it holds until it is done with it."""
    with _scratch_lock:
        for buffers in _all_scratch:
            buffers.clear()


def row_sums(rows, values, n_rows):
    """Sum ``values`` per row.

    Parameters
    ----------
    rows : (m,) int
    values : (m,) or (m, k) float
    n_rows : int

    Returns
    -------
    (n_rows,) or (n_rows, k) float64
    """
    if values.ndim == 1:
        return np.bincount(rows, weights=values, minlength=n_rows)
    out = np.empty((n_rows, values.shape[1]))
    for k in range(values.shape[1]):
        out[:, k] = np.bincount(rows, weights=values[:, k], minlength=n_rows)
    return out


class StencilTable:
    """A sparse linear map from ``n_cols`` inputs to ``n_rows`` outputs.

    Output row ``r`` is ``sum(weights[k] * x[cols[k]])`` over the entries
    ``k`` with ``rows[k] == r``.  Every row has at least one entry.

    Parameters
    ----------
    rows, cols : (nnz,) int
    weights : (nnz,) float
    n_rows, n_cols : int
    """

    __slots__ = ("rows", "cols", "weights", "n_rows", "n_cols", "blocks")

    def __init__(self, rows, cols, weights, n_rows, n_cols, blocks=None):
        self.rows = np.ascontiguousarray(rows, dtype=INDEX)
        self.cols = np.ascontiguousarray(cols, dtype=INDEX)
        self.weights = np.ascontiguousarray(weights, dtype=np.float64)
        self.n_rows, self.n_cols = int(n_rows), int(n_cols)
        #: None, or ``(row_bounds, entry_bounds)``: the entries of rows
        #: ``row_bounds[i]:row_bounds[i + 1]`` are entries
        #: ``entry_bounds[i]:entry_bounds[i + 1]`` (:func:`table_from_pieces`)
        self.blocks = blocks

    @property
    def nnz(self):
        """int: number of (row, column, weight) entries."""
        return self.rows.size

    def apply(self, values):
        """Push per-input values through the table.

        Parameters
        ----------
        values : (n_cols,) or (n_cols, k) array

        Returns
        -------
        (n_rows,) or (n_rows, k) float64 array
            A (n_rows, k) result is column-major (Fortran order): every
            column is one contiguous array, which is what the next level's
            gathers and the normal computations read.
        """
        values = np.asarray(values, dtype=np.float64)
        if values.shape[0] != self.n_cols:
            raise ValueError(f"expected {self.n_cols} values, got {values.shape[0]}")
        parts = threads.threads_for(self.nnz, MIN_ENTRIES_PER_THREAD)
        if parts > 1:
            return self._apply_blocks(values, parts)
        if values.ndim == 1:
            return row_sums(self.rows, values[self.cols] * self.weights, self.n_rows)
        out = np.empty((values.shape[1], self.n_rows))
        gathered = scratch(self.nnz)
        for k in range(values.shape[1]):
            column = np.ascontiguousarray(values[:, k])  # a view when column-major already
            np.take(column, self.cols, out=gathered, mode="clip")  # cols are valid
            gathered *= self.weights
            out[k] = np.bincount(self.rows, weights=gathered, minlength=self.n_rows)
        return out.T

    def _apply_blocks(self, values, parts):
        """:meth:`apply` by ``parts`` threads, one block of rows each.

        Each block gathers, weighs and sums its own entries exactly as the
        one-thread path does all of them (``take``, ``*=``, ``bincount`` from
        zero, in the entries' order), so every row's sum is bit-identical.
        """
        if self.blocks is None or len(self.blocks[0]) - 1 != parts:
            self._lay_out(parts)
        rows, cols, weights = self.rows, self.cols, self.weights
        row_bounds, entry_bounds = self.blocks
        columns = [values] if values.ndim == 1 else [
            np.ascontiguousarray(values[:, k]) for k in range(values.shape[1])]
        out = np.empty((len(columns), self.n_rows))

        def block(i):
            r0, r1 = row_bounds[i], row_bounds[i + 1]
            e0, e1 = entry_bounds[i], entry_bounds[i + 1]
            local = rows[e0:e1] if r0 == 0 else np.subtract(rows[e0:e1], r0,
                                                            out=scratch(e1 - e0, INDEX))
            gathered = scratch(e1 - e0)
            for k, column in enumerate(columns):
                if values.ndim == 1:  # as values[cols] * weights
                    np.multiply(column[cols[e0:e1]], weights[e0:e1], out=gathered)
                else:
                    np.take(column, cols[e0:e1], out=gathered, mode="clip")
                    gathered *= weights[e0:e1]
                out[k, r0:r1] = np.bincount(local, weights=gathered, minlength=r1 - r0)

        threads.run(block, range(parts))
        return out[0] if values.ndim == 1 else out.T

    def _lay_out(self, parts):
        """Lay the entries out in ``parts`` row blocks (see :func:`table_from_pieces`)."""
        laid = table_from_pieces([self.rows], [self.cols], [self.weights], self.n_rows,
                                 self.n_cols, parts)
        self.rows, self.cols, self.weights, self.blocks = (
            laid.rows, laid.cols, laid.weights, laid.blocks)

    def row(self, r):
        """Columns and weights of one row, as a dict ``{column: weight}``
        (repeated columns summed).  Meant for tests and inspection."""
        take = self.rows == r
        out = {}
        for c, w in zip(self.cols[take].tolist(), self.weights[take].tolist()):
            out[c] = out.get(c, 0.0) + w
        return out

    def entry_counts(self):
        """(n_rows,) int: how many entries each row has."""
        return np.bincount(self.rows, minlength=self.n_rows)


def kept(mask, *arrays):
    """The entries of ``arrays`` where ``mask`` is True: the arrays themselves
    when it is True everywhere (a closed mesh without creases), with no copies."""
    if mask.all():
        return arrays
    return tuple(a[mask] for a in arrays)


class TablelessMap:
    """Base of the linear maps applied without a table (the masks formed from the mesh).

    Such a map is a level's (or the limit's) subdivision matrix as a
    :class:`StencilTable` is, and positions, normals and any other per-vertex
    values go through it alike (Alexa & Boubekeur 2008, §3); only the
    entries are not stored.

    A subclass sets ``n_rows``, ``n_cols`` and ``_work`` (the entries one
    column's apply goes through, for the thread count) and defines
    :meth:`_column` (one column of the result) and :meth:`_whole_table` (the
    same map as a :class:`StencilTable`).  :meth:`apply` works the columns
    out side by side on the pool, each as in one thread, so the result is the
    same whatever the thread count; a subclass's rest (a
    :class:`StencilTable` of the rows the columns leave at zero: creases,
    boundaries, extraordinary vertices; :meth:`_set_rest`) is added on top, on
    its own rows.  The whole table is
    built on first read of its entries (``rows``, ``cols``, ``weights``,
    ``nnz``, ``blocks``, :meth:`entry_counts`, :meth:`row`) and kept: the
    same interface as a :class:`StencilTable`.
    """

    _table = None
    #: what is added onto the rows the columns leave at zero (:meth:`_set_rest`): each
    #: part has ``add_to(values, out)``, as :class:`FewRows`
    _rest = ()
    #: True for a map whose columns hold the interpreter lock most of their time
    #: (``np.add.at``): side by side on threads they would take turns and lose, so
    #: they run one after the other in the calling thread
    _holds_gil = False

    @property
    def table(self):
        """StencilTable: the whole map as a table (built on first use, kept)."""
        if self._table is None:
            self._table = self._whole_table()
        return self._table

    rows = property(lambda self: self.table.rows)
    cols = property(lambda self: self.table.cols)
    weights = property(lambda self: self.table.weights)
    nnz = property(lambda self: self.table.nnz)
    blocks = property(lambda self: self.table.blocks)

    def entry_counts(self):
        """(n_rows,) int: the table's entries per row (:meth:`StencilTable.entry_counts`)."""
        return self.table.entry_counts()

    def row(self, r):
        """One row as ``{column: weight}`` (:meth:`StencilTable.row`)."""
        return self.table.row(r)

    def apply(self, values):
        """The map applied to per-column values (:meth:`StencilTable.apply`).

        Parameters
        ----------
        values : (n_cols,) or (n_cols, k) float

        Returns
        -------
        (n_rows,) or (n_rows, k) float64
            Column-major when 2-D, as :meth:`StencilTable.apply`.
        """
        values = np.asarray(values, dtype=np.float64)
        if values.shape[0] != self.n_cols:
            raise ValueError(f"expected {self.n_cols} values, got {values.shape[0]}")
        columns = [values] if values.ndim == 1 else [
            np.ascontiguousarray(values[:, k]) for k in range(values.shape[1])]
        out = np.empty((len(columns), self.n_rows))
        work = 0 if self._holds_gil else self._work * len(columns)
        threads.run_sized(lambda k: self._column(columns[k], out[k]), range(len(columns)),
                          work, MIN_ENTRIES_PER_THREAD)
        out = out[0] if values.ndim == 1 else out.T
        for part in self._rest:
            part.add_to(values, out)
        return out

    def _set_rest(self, table, *parts):
        """Add ``table`` (``n_rows`` by ``n_cols``; as :class:`FewRows`, left out if it
        has no entries) and any other ``parts`` (each with ``add_to(values, out)``, as
        :meth:`FewRows.add_to`) on top of the columns in :meth:`apply`."""
        self._rest = ((FewRows(table),) if table.nnz else ()) + parts

    def _column(self, x, out):
        """Write the map of one column ``x`` (n_cols,) into ``out`` (n_rows,)."""
        raise NotImplementedError

    def _whole_table(self):
        """StencilTable: the same map with its entries."""
        raise NotImplementedError


class FewRows:
    """A few rows of a linear map, kept compactly and added onto their rows.

    The rows a tableless map's columns leave at zero (creases, boundaries,
    extraordinary vertices: :meth:`TablelessMap._set_rest`), as a
    :class:`StencilTable` of those rows alone would hold them but in half its
    bytes: the entries row after row, so that each row is one segment (its
    first entry in ``starts``, no row per entry), int32 columns.  Adding them
    onto the map's result makes no array of all its rows (at 500k faces out
    the limit mask's creases and corners made one of 12 MB, almost all
    zeros, at the step that holds the most).  Butterfly keeps one at every
    level: 132k entries at every level of Spot (3.2 MB as a table, 1.6 MB
    here).

    Parameters
    ----------
    table : StencilTable
        With at least one entry.

    Attributes
    ----------
    rows : (m,) int32
        The rows with entries, in order.
    starts : (m,) int
        Each row's first entry.
    cols : (nnz,) int32
    weights : (nnz,) float64
    """

    __slots__ = ("rows", "starts", "cols", "weights")

    def __init__(self, table):
        order = np.argsort(table.rows, kind="stable")  # a row's entries keep their order
        rows = table.rows[order]
        self.starts = np.flatnonzero(np.concatenate(([True], rows[1:] != rows[:-1])))
        self.rows = rows[self.starts].astype(LEVEL_INDEX)
        del rows
        self.cols = table.cols[order].astype(LEVEL_INDEX)
        self.weights = table.weights[order]

    def add_to(self, values, out):
        """``out += T @ values`` on the rows with entries (``T`` the table given).

        Parameters
        ----------
        values : (n_cols,) or (n_cols, k) float
        out : (n_rows,) or (n_rows, k) float
            Changed in place (a transposed, column-major view too).
        """
        for k in range(1 if values.ndim == 1 else values.shape[1]):
            column = values if values.ndim == 1 else values[:, k]
            gathered = column[self.cols]  # indexing: np.take would copy the int32 columns
            gathered *= self.weights
            target = out if out.ndim == 1 else out[:, k]
            target[self.rows] += np.add.reduceat(gathered, self.starts)


class StencilBuilder:
    """Collects (row, column, weight) entries group by group.

    Schemes add whole groups at once -- "every boundary edge point takes half
    of each end" -- as arrays, then call :meth:`build`.
    """

    def __init__(self, n_rows, n_cols):
        self.n_rows, self.n_cols = int(n_rows), int(n_cols)
        self._rows, self._cols, self._weights = [], [], []

    def add(self, rows, cols, weights):
        """Add entries; ``weights`` may be a scalar or broadcast to ``rows``."""
        rows = np.asarray(rows, dtype=INDEX).ravel()
        cols = np.asarray(cols, dtype=INDEX).ravel()
        # a scalar weight stays a broadcast view: build() writes it out once
        weights = np.broadcast_to(np.asarray(weights, dtype=np.float64), rows.shape)
        self._rows.append(rows)
        self._cols.append(cols)
        self._weights.append(weights)

    def build(self, blocks=False):
        """The collected entries as a :class:`StencilTable`.

        Parameters
        ----------
        blocks : bool
            Lay the entries out in row blocks now, in place of their plain
            concatenation (:func:`table_from_pieces`), if the table is large
            enough for threads: for a table that will be applied (a level's
            scheme table, the limit positions).  That costs about 1.5x the
            concatenation; without it, a table is laid out on its first
            threaded :meth:`~StencilTable.apply` (the concatenation and the
            layout, about 2.5x), and a table never applied costs nothing more.
        """
        if not self._rows:
            empty = np.zeros(0, dtype=INDEX)
            return StencilTable(empty, empty, np.zeros(0), self.n_rows, self.n_cols)
        return table_from_pieces(self._rows, self._cols, self._weights, self.n_rows,
                                 self.n_cols, None if blocks else 1)


def table_from_pieces(rows, cols, weights, n_rows, n_cols, parts=None):
    """A :class:`StencilTable` of the concatenated entries, laid out in row blocks.

    The entries of the first block of rows come first, then those of the
    second, and so on; inside a block they keep their order in the
    concatenation, so every row's entries are in the same order as there.
    The blocks hold about as many entries each (their row boundaries are
    placed on a sample of the rows).  The layout is made by the pool
    (:mod:`.threads`): every stretch of entries labels its own with their
    block, then moves them to their place, in place of the plain
    concatenation.

    Parameters
    ----------
    rows, cols : list of (m_i,) int
    weights : list of (m_i,) float
        The pieces (e.g. a builder's rule groups); a piece of weights may be
        a broadcast view.
    n_rows, n_cols : int
    parts : int, optional
        Blocks; by default as many as threads pay for
        (:func:`.threads.blocks_for`).  1: the plain concatenation.

    Returns
    -------
    StencilTable
        With :attr:`StencilTable.blocks` set when ``parts`` > 1.
    """
    nnz = sum(r.size for r in rows)
    if parts is None:  # also in a pool thread (the limit tables): laid out for later applies
        parts = threads.blocks_for(nnz, MIN_ENTRIES_PER_THREAD)
    if parts <= 1:
        return StencilTable(np.concatenate(rows), np.concatenate(cols),
                            np.concatenate(weights), n_rows, n_cols)
    inner = _inner_row_bounds(rows, n_rows, parts)
    label = np.uint8 if parts <= 256 else np.uint16
    size = -(-nnz // parts)  # stretches of entries, each in one piece
    stretches = [(i, a, min(a + size, r.size)) for i, r in enumerate(rows)
                 for a in range(0, r.size, size)]

    def labelled(stretch):
        i, a, b = stretch
        if parts == 2:  # one comparison, no search
            block = np.greater_equal(rows[i][a:b], inner[0]).view(np.uint8)
        else:
            block = np.searchsorted(inner, rows[i][a:b], side="right").astype(label)
        return block, np.bincount(block, minlength=parts)

    labels = threads.run(labelled, stretches)
    counts = np.array([c for _, c in labels], dtype=INDEX).reshape(len(stretches), parts)
    entry_bounds = np.concatenate(([0], np.cumsum(counts.sum(axis=0))))
    starts = entry_bounds[:-1] + np.cumsum(counts, axis=0) - counts  # (stretch, block)
    out_rows = np.empty(nnz, dtype=INDEX)
    out_cols = np.empty(nnz, dtype=INDEX)
    out_weights = np.empty(nnz)

    def move(j):
        i, a, b = stretches[j]
        w = np.broadcast_to(weights[i], rows[i].shape)
        block = labels[j][0]
        # by block, keeping the order: a search per block for a few, else one stable sort
        order = np.argsort(block, kind="stable") if parts > _FEW_BLOCKS else None
        at = 0
        for p in range(parts):
            n = int(counts[j, p])
            if n == 0:
                continue
            pick = order[at:at + n] if order is not None else np.flatnonzero(block == p)
            to = slice(int(starts[j, p]), int(starts[j, p]) + n)
            np.take(rows[i][a:b], pick, out=out_rows[to], mode="clip")  # picks are valid
            np.take(cols[i][a:b], pick, out=out_cols[to], mode="clip")
            if w.ndim and w.strides[0] == 0:  # one weight for the whole piece
                out_weights[to] = w[0]
            else:
                np.take(w[a:b], pick, out=out_weights[to], mode="clip")
            at += n
        labels[j] = None  # free the stretch's labels

    threads.run(move, range(len(stretches)))
    row_bounds = [0, *inner.tolist(), int(n_rows)]
    return StencilTable(out_rows, out_cols, out_weights, n_rows, n_cols,
                        blocks=(row_bounds, entry_bounds.tolist()))


def _inner_row_bounds(rows, n_rows, parts):
    """The ``parts - 1`` row boundaries between blocks of about equal entries
    (ascending; equal boundaries leave a block empty)."""
    sample = np.concatenate([r[::_SAMPLE_STRIDE] for r in rows])
    if sample.size < parts:
        return np.array(threads.even_bounds(n_rows, parts)[1:-1], dtype=INDEX)
    kth = [sample.size * p // parts for p in range(1, parts)]
    return np.partition(sample, kth)[kth].astype(INDEX)
