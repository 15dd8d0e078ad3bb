"""Stencil tables: one subdivision level as a sparse linear map.

Every refined vertex is an affine combination of coarse vertices.  A
:class:`StencilTable` stores those combinations row by row (compressed sparse
rows: ``offsets``, ``indices``, ``weights``), is built once from the topology,
and is then applied to positions, normals, blend weights or any other
per-vertex quantity.  This is the paper's central observation (Alexa &
Boubekeur 2008, §3): normals go through the same masks as positions.
"""

import numpy as np

from .topology import INDEX, group_sorted


class StencilTable:
    """A sparse, row-compressed linear map from ``n_cols`` inputs to ``n_rows`` outputs.

    Output row ``r`` is ``sum(weights[k] * x[indices[k]])`` for ``k`` in
    ``offsets[r]:offsets[r + 1]``.  Every row has at least one entry, and a
    row's columns are unique and sorted.

    Parameters
    ----------
    offsets : (n_rows + 1,) int
    indices : (nnz,) int
    weights : (nnz,) float
    n_cols : int
    """

    __slots__ = ("offsets", "indices", "weights", "n_cols", "_row_ids")

    def __init__(self, offsets, indices, weights, n_cols):
        self.offsets = np.ascontiguousarray(offsets, dtype=INDEX)
        self.indices = np.ascontiguousarray(indices, dtype=INDEX)
        self.weights = np.ascontiguousarray(weights, dtype=np.float64)
        self.n_cols = int(n_cols)
        self._row_ids = None

    @classmethod
    def from_entries(cls, rows, cols, weights, n_rows, n_cols):
        """Build a table from unordered (row, column, weight) triples.

        Triples with the same row and column are summed; zero weights are
        kept only where a row would otherwise be empty.

        Parameters
        ----------
        rows, cols : (m,) int
        weights : (m,) float
        n_rows, n_cols : int

        Returns
        -------
        StencilTable
        """
        rows = np.asarray(rows, dtype=INDEX)
        cols = np.asarray(cols, dtype=INDEX)
        weights = np.asarray(weights, dtype=np.float64)
        key = rows * max(n_cols, 1) + cols
        order, starts, _ = group_sorted(key)
        w = np.add.reduceat(weights[order], starts) if key.size else weights[:0]
        r = key[order[starts]] // max(n_cols, 1)
        c = key[order[starts]] % max(n_cols, 1)
        keep = w != 0
        counts = np.bincount(r[keep], minlength=n_rows)
        # a row whose weights all cancelled keeps its entries (it is still a row)
        lost = np.flatnonzero(counts == 0)
        if lost.size:
            keep |= np.isin(r, lost)
            counts = np.bincount(r[keep], minlength=n_rows)
        if np.any(counts == 0):
            empty = np.flatnonzero(counts == 0)
            raise AssertionError(f"stencil rows without entries: {empty[:5]}")
        offsets = np.zeros(n_rows + 1, dtype=INDEX)
        np.cumsum(counts, out=offsets[1:])
        return cls(offsets, c[keep], w[keep], n_cols)

    @classmethod
    def identity(cls, n):
        """The table that copies ``n`` values."""
        idx = np.arange(n, dtype=INDEX)
        return cls(np.arange(n + 1, dtype=INDEX), idx, np.ones(n), n)

    @property
    def n_rows(self):
        return self.offsets.size - 1

    @property
    def nnz(self):
        return self.indices.size

    @property
    def row_ids(self):
        """(nnz,) int: the output row of every entry."""
        if self._row_ids is None:
            self._row_ids = np.repeat(np.arange(self.n_rows, dtype=INDEX),
                                      np.diff(self.offsets))
        return self._row_ids

    def apply(self, values):
        """Push per-input values through the table.

        Parameters
        ----------
        values : (n_cols,) or (n_cols, k) array

        Returns
        -------
        (n_rows,) or (n_rows, k) float64 array
        """
        values = np.asarray(values, dtype=np.float64)
        if values.shape[0] != self.n_cols:
            raise ValueError(f"expected {self.n_cols} values, got {values.shape[0]}")
        if self.n_rows == 0:
            return np.zeros((0,) + values.shape[1:])
        w = self.weights if values.ndim == 1 else self.weights[:, None]
        return np.add.reduceat(values[self.indices] * w, self.offsets[:-1], axis=0)

    def row(self, r):
        """Columns and weights of one row, as a dict ``{column: weight}``."""
        s = slice(self.offsets[r], self.offsets[r + 1])
        return dict(zip(self.indices[s].tolist(), self.weights[s].tolist()))

    def to_dense(self):
        """The table as a dense ``(n_rows, n_cols)`` matrix (small meshes only)."""
        m = np.zeros((self.n_rows, self.n_cols))
        m[self.row_ids, self.indices] = self.weights
        return m


class StencilBuilder:
    """Collects (row, column, weight) triples group by group.

    Schemes add whole groups at once -- "every boundary edge point takes half
    of each end" -- as arrays, then call :meth:`build`.
    """

    def __init__(self, n_rows, n_cols):
        self.n_rows, self.n_cols = int(n_rows), int(n_cols)
        self._rows, self._cols, self._weights = [], [], []

    def add(self, rows, cols, weights):
        """Add triples; ``weights`` may be a scalar or broadcast to ``rows``."""
        rows = np.asarray(rows, dtype=INDEX).ravel()
        cols = np.asarray(cols, dtype=INDEX).ravel()
        weights = np.broadcast_to(np.asarray(weights, dtype=np.float64), rows.shape)
        self._rows.append(rows)
        self._cols.append(cols)
        self._weights.append(weights.ravel())

    def build(self):
        """The collected triples as a :class:`StencilTable`."""
        if not self._rows:
            return StencilTable.from_entries([], [], [], self.n_rows, self.n_cols)
        return StencilTable.from_entries(np.concatenate(self._rows),
                                         np.concatenate(self._cols),
                                         np.concatenate(self._weights),
                                         self.n_rows, self.n_cols)
