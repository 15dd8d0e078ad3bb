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
"""

import threading

import numpy as np

from .topology import INDEX

_scratch = threading.local()


def scratch(size):
    """A float64 work array of ``size`` entries, reused from call to call.

    Applying a table needs one temporary as long as the table; on a large
    mesh, allocating (and first touching) a fresh one per column and level
    costs about as much as the multiplication it holds.  The array grows as needed and is kept (per thread) until
    :func:`release_scratch`.  Its contents are garbage.
    """
    buffer = getattr(_scratch, "buffer", None)
    if buffer is None or buffer.size < size:
        buffer = _scratch.buffer = np.empty(max(size, 1))
    return buffer[:size]


def release_scratch():
    """Free the work array of :func:`scratch` (e.g. after a run)."""
    _scratch.buffer = None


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

    __slots__ = ("rows", "cols", "weights", "n_rows", "n_cols")

    def __init__(self, rows, cols, weights, n_rows, n_cols):
        self.rows = np.ascontiguousarray(rows, dtype=INDEX)
        self.cols = np.ascontiguousarray(cols, dtype=INDEX)
        self.weights = np.ascontiguousarray(weights, dtype=np.float64)
        self.n_rows, self.n_cols = int(n_rows), int(n_cols)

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

    def build(self):
        """The collected entries as a :class:`StencilTable`."""
        if not self._rows:
            empty = np.zeros(0, dtype=INDEX)
            return StencilTable(empty, empty, np.zeros(0), self.n_rows, self.n_cols)
        return StencilTable(np.concatenate(self._rows), np.concatenate(self._cols),
                            np.concatenate(self._weights), self.n_rows, self.n_cols)
