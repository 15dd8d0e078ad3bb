"""A plan's tables laid out for a data-parallel evaluator (Blender's Geometry Nodes).

A deforming cage is subdivided every frame: only the positions (and so the
normals) change, the tables of the plan (:class:`.plan.Plan`) stay.  An
evaluator that gathers fast but sums by group slowly -- Geometry Nodes'
*Sample Index* against its *Accumulate Field* -- wants each table as rows of
equal width: row ``r`` is ``sum(w[j, r] * x[c[j, r]] for j < width)``, every
slot ``j`` one gather.  :class:`GatherProgram` lays every level's table out
like that on one array of **rows** (one row per vertex of every level), the
rows of a level sorted by their number of entries into **blocks** of one
width, so hardly any slot is padding.

The program keeps what the pipeline (:func:`.pipeline.evaluate`) does: the
positions go through the scheme's tables (or the linear ones for
``geometry='FLAT'``); the base normals come from the mesh of level
``normal_level`` and go through every further level's table, normalized
after each level (a single composed table normalized once is off by up to
3.5 degrees at p99 on coarse cages, so the levels stay apart); with sharp
edges they live on the mesh cut along them (:mod:`.sharp`), one row per fan.
:meth:`GatherProgram.simulate` evaluates the program with numpy, the
reference for any other evaluator.

Not laid out (the caller keeps the rest pose or its own rules): the spherical
average (the program averages linearly) and the fallbacks for normals that
cancel out.
"""

from dataclasses import dataclass, field

import numpy as np

from .normals import normalize
from .sharp import sharp_half_edges
from .topology import INDEX

#: A group of rows with fewer than this share of a level's rows is padded into
#: the next wider block instead of getting its own (fewer blocks to evaluate).
SMALL_GROUP = 0.02
#: ... and so does a group of fewer rows than this: every block costs an evaluator
#: a pass of its own, which on a small mesh costs more than the padding saves.
MIN_BLOCK_ROWS = 20_000


@dataclass
class Block:
    """Rows ``start`` to ``stop`` (of the program's rows), each with ``width`` slots.

    ``final``: the rows are complete once summed (normals are normalized
    there); False for rows that spill and for the spilled parts, which
    :attr:`Stage.combines` adds up first.
    """

    start: int
    stop: int
    width: int
    final: bool = True


@dataclass
class Stage:
    """One level's table: which rows it fills, from what.

    Attributes
    ----------
    level : int
        The level the stage computes (1 = the first subdivision).
    start, stop : int
        Its rows in the program (a level's rows are contiguous).
    blocks : list of Block
    source : {'CAGE', 'BASE', 'ROWS'}
        What its slots index: the input mesh's vertices (level 1; for the
        normals too when they share it: the base normals of the input's
        vertices), the base mesh of the normals (see :class:`BaseNormals`),
        or rows of the previous stage of the same quantity.
    row_of : (n,) int
        The program row of every vertex of the level (of its normal space
        for normals).
    combines : list of (start, stop, offset)
        After the blocks: rows ``start`` to ``stop`` add the row ``offset``
        further on (the entries they spilled), in this order.
    finish : (start, stop) or None
        The rows that spilled: normals are normalized there after the combines.
    """

    level: int
    start: int
    stop: int
    blocks: list
    source: str
    row_of: np.ndarray = field(repr=False)
    combines: list = field(default_factory=list)
    finish: tuple = None


@dataclass
class BaseNormals:
    """Where the base normals (paper §4.1) come from.

    Attributes
    ----------
    level : int
        ``normal_level``: 0 is the input mesh, ``levels`` the finest mesh.
    domain : {'POINT', 'CORNER'}
        Vertex normals of the base mesh, or corner normals (one per fan of
        faces between sharp edges, and per copy of a cut non-manifold vertex).
    stored_rows : (start, stop) or None
        For ``0 < level < levels`` when the normals share the positions'
        rows: the base normals are first stored on the rows of the level's
        positions (``mesh_vertex`` says which vertex of the level's mesh
        each of those rows is); None when the first normal stage reads the
        base mesh itself.
    mesh_vertex : (stop - start,) int or None
    """

    level: int
    domain: str
    stored_rows: tuple = None
    mesh_vertex: np.ndarray = field(default=None, repr=False)


class GatherProgram:
    """Every level's table as equal-width gathers, for one plan and settings.

    Parameters
    ----------
    plan : Plan
    settings : Settings
        ``levels``, ``normal_level`` and ``geometry`` are read (and the plan
        must fit them).

    Attributes
    ----------
    n_rows : int
        Rows of the program (the vertices of every level, twice for levels
        whose normals need tables of their own).
    width : int
        Slots per row: the width that all but :data:`SMALL_GROUP` of the rows of
        the table with the most rows fit in (wider rows spill, see
        :meth:`_stage`); also ``cap``.
    cols : (width, n_rows) int32
        What slot ``j`` of each row gathers (see :attr:`Stage.source`).
    weights : (width, n_rows) float32
        Its weight; 0 in padding slots.
    limit : bool
        Whether the positions and normals go through the limit masks of the
        finest level as one more stage (``use_limit_surface``, Catmull-Clark
        and Loop: :mod:`.limit`).
    positions : list of Stage
        Levels 1 to ``levels``, then the limit stage.
    normals : list of Stage
        Levels ``normal_level + 1`` to ``levels``, then the limit stage (empty
        when the base normals are the finest mesh's own).  A stage may be the
        positions' stage itself (same table, same rows): then the normals are
        another value on the same rows.
    base : BaseNormals
    position_rows : (V,) int
        The row of every vertex's position of the finest level (on the limit
        surface with :attr:`limit`).
    refined_rows : (V,) int
        The row of every vertex's refined position of the finest level (before
        the limit masks; the same as ``position_rows`` without them).
    normal_rows : (V,) or (C,) int, or None
        The row of the subdivided normal of every finest vertex
        (``normal_domain`` 'POINT') or corner ('CORNER'); None when the base
        normals are the finest mesh's own normals.
    normal_domain : {'POINT', 'CORNER'}
        'CORNER' with sharp edges: each side of a sharp edge has its own normal.
    level_mesh_rows : (V_k,) int or None
        For ``normal_level > 0`` (when there are normal stages): the row of
        every vertex's refined position on the mesh of level ``normal_level``,
        whose normals are the base.
    """

    def __init__(self, plan, settings):
        if not plan.fits(settings):
            raise ValueError("the plan was built for other scheme, levels or boundary settings")
        self.plan = plan
        levels, k = settings.levels, settings.normal_level
        flat = settings.geometry == "FLAT"
        sharp = plan.sharp is not None
        limit = bool(getattr(settings, "use_limit_surface", False)) and bool(
            getattr(plan, "has_limit", False))
        self.limit = limit
        position_tables = [level.linear if flat else level.stencil for level in plan.levels]
        normal_tables = [plan.normal_stencil(depth) for depth in range(k, levels)]
        if limit:  # one more table at the finest level (ops_subdiv/limit.py)
            if not flat:  # flat positions lie on the coarse faces, their own limit
                position_tables.append(plan.limit_stencils().position)
            normal_tables.append(plan.normal_limit_stencil())
        # the widest table of a plan is a coarse level's (n-gons, poles); its rows are few,
        # so the common width of the table with the most rows serves them all (the
        # coarse rows spill), and the slots of every row stay few
        self.cap = _common_width(max(position_tables + normal_tables, key=lambda t: t.n_rows))
        self._cols, self._weights, self._sizes, self.n_rows = [], [], [], 0
        origin = plan.cleaned.vertex_origin
        self.positions = []
        for step, table in enumerate(position_tables):
            if step == 0:
                cols = table.cols if origin is None else origin[table.cols]
                self.positions.append(self._stage(table, cols, 1, "CAGE"))
            else:
                self.positions.append(self._stage(
                    table, self.positions[-1].row_of[table.cols], step + 1, "ROWS"))
        # the normals share the positions' rows where their tables and inputs are the same
        copies = origin is not None
        domain = "CORNER" if sharp or (k == 0 and copies) else "POINT"
        shared = (not sharp and not (k == 0 and copies)
                  and len(normal_tables) == len(position_tables) - k
                  and all(n is p for n, p in zip(normal_tables, position_tables[k:])))
        self.base = BaseNormals(k, domain)
        if normal_tables and shared and k > 0:
            stage = self.positions[k - 1]
            self.base = BaseNormals(k, domain, (stage.start, stage.start + stage.row_of.size),
                                    np.argsort(stage.row_of).astype(INDEX))
        self.normals = []
        for step, table in enumerate(normal_tables):
            if shared:
                self.normals.append(self.positions[k + step])
            elif step == 0:
                self.normals.append(self._stage(table, self._base_index(k, domain)[table.cols],
                                                k + 1, "BASE"))
            else:
                self.normals.append(self._stage(
                    table, self.normals[-1].row_of[table.cols], k + step + 1, "ROWS"))
        self.width = self.cap
        self.cols = np.zeros((self.width, self.n_rows), dtype=np.int32)
        self.weights = np.zeros((self.width, self.n_rows), dtype=np.float32)
        offset = 0
        for cols, weights, n in zip(self._cols, self._weights, self._sizes):
            for j, (c, w) in enumerate(zip(cols, weights)):
                self.cols[j, offset:offset + n] = c
                self.weights[j, offset:offset + n] = w
            offset += n
        del self._cols, self._weights, self._sizes
        self.position_rows = self.positions[-1].row_of
        self.refined_rows = self.positions[levels - 1].row_of
        self.normal_domain = domain
        if not self.normals:
            self.normal_rows = None
        elif domain == "CORNER":
            topo, _ = plan.normal_space(levels)
            self.normal_rows = self.normals[-1].row_of[topo.corner_verts]
        else:
            self.normal_rows = self.normals[-1].row_of
        self.level_mesh_rows = (self.positions[k - 1].row_of if self.normals and k > 0
                                else None)

    def _base_index(self, depth, domain):
        """For every vertex of the base normal space at ``depth``, what the
        first normal stage gathers: a vertex, or a corner with that vertex (of
        the input mesh at depth 0, of the level's mesh otherwise)."""
        topo, _ = self.plan.normal_space(depth)
        if domain == "POINT":
            return np.arange(topo.n_verts, dtype=INDEX)
        corners = np.empty(topo.n_verts, dtype=INDEX)
        corners[topo.corner_verts[::-1]] = np.arange(topo.corner_verts.size - 1, -1, -1,
                                                     dtype=INDEX)  # each vertex's first corner
        if depth == 0 and self.plan.cleaned.corner_origin is not None:
            corners = self.plan.cleaned.corner_origin[corners]
        return corners

    def _stage(self, table, cols, level, source):
        """Lay one table out after the rows so far.

        The table's rows come first, sorted by entry count; a row with more
        than :attr:`cap` entries keeps its first ``cap`` and *spills* the rest
        into further rows (``cap`` at a time) after them, which are added to
        it afterwards (:attr:`Stage.combines`).  So a rare high-valence vertex
        does not widen every row.
        """
        cap = self.cap
        counts = np.bincount(table.rows, minlength=table.n_rows)
        first = np.cumsum(counts) - counts
        by_count = np.argsort(counts, kind="stable")  # main row i is table row by_count[i]
        sorted_counts = counts[by_count]
        n = table.n_rows
        start = self.n_rows
        chunks = np.maximum(1, -(-sorted_counts // cap))  # ceil, and one chunk for an empty row
        # program rows: the main rows, then each further chunk of the rows that have one
        row_table, row_chunk = [by_count], [np.zeros(n, dtype=INDEX)]
        groups = [(0, int(np.searchsorted(sorted_counts, cap, side="right")), True)]
        groups.append((groups[0][1], n, False))  # main rows that spill: summed later
        combines, offset = [], n
        chunk_base, chunk_low = [0], [0]  # per chunk: its first program row, first main row
        for m in range(1, int(chunks.max()) if n else 1):
            lo = int(np.searchsorted(chunks, m, side="right"))  # rows with more than m chunks
            row_table.append(by_count[lo:])
            row_chunk.append(np.full(n - lo, m, dtype=INDEX))
            combines.append((start + lo, start + n, offset - lo))
            chunk_base.append(offset)
            chunk_low.append(lo)
            offset += n - lo
        if offset > n:  # the spilled parts: few rows, one block as wide as the widest
            groups.append((n, offset, False))
        row_table, row_chunk = np.concatenate(row_table), np.concatenate(row_chunk)
        row_entries = np.clip(counts[row_table] - row_chunk * cap, 0, cap)
        # every entry, in row order (stable), to its slot and program row: one scatter
        order = _stable_order(table.rows, table.n_rows)
        rows = table.rows[order]
        rank = np.arange(rows.size, dtype=INDEX) - first[rows]  # within its row
        chunk, slot = np.divmod(rank, cap)
        main = np.empty(n, dtype=INDEX)
        main[by_count] = np.arange(n, dtype=INDEX)
        program_row = main[rows]
        if len(chunk_base) > 1:
            program_row += (np.asarray(chunk_base, dtype=INDEX)[chunk]
                            - np.asarray(chunk_low, dtype=INDEX)[chunk])
        flat = slot * offset + program_row
        slot_cols = np.zeros(cap * offset, dtype=np.int32)
        slot_weights = np.zeros(cap * offset, dtype=np.float32)
        slot_cols[flat] = cols[order]
        slot_weights[flat] = table.weights[order]
        slot_cols = list(slot_cols.reshape(cap, offset))
        slot_weights = list(slot_weights.reshape(cap, offset))
        blocks = []
        for lo, hi, final in groups:
            if hi == lo:
                continue
            if lo >= n:  # not sorted: one block
                widths = np.full(hi - lo, row_entries[lo:hi].max())
            else:
                widths = _block_widths(row_entries[lo:hi])
            for w in np.unique(widths):
                rows = lo + np.flatnonzero(widths == w)
                blocks.append(Block(start + int(rows[0]), start + int(rows[-1]) + 1, int(w),
                                    final))
        row_of = np.empty(n, dtype=INDEX)
        row_of[by_count] = start + np.arange(n, dtype=INDEX)
        self._cols.append(slot_cols)
        self._weights.append(slot_weights)
        self._sizes.append(offset)
        self.n_rows += offset
        spilled = groups[1]
        return Stage(level, start, self.n_rows, blocks, source, row_of, combines,
                     (start + spilled[0], start + spilled[1]) if spilled[1] > spilled[0]
                     else None)

    def simulate(self, cage_positions, base_normals):
        """Evaluate the program with numpy, as any evaluator must.

        Parameters
        ----------
        cage_positions : (V_in, 3) float
        base_normals : callable
            ``base_normals(positions)`` -> the base normals, given the
            positions of the base mesh (the input's at ``normal_level`` 0):
            one per vertex ('POINT') or per corner ('CORNER') of that mesh.

        Returns
        -------
        positions : (V, 3) float64
            The finest level's positions.
        normals : (V, 3) or (C, 3) float64 or None
            The subdivided normals per finest vertex or corner; None when the
            base normals are the finest mesh's own.
        """
        values = {"P": np.zeros((self.n_rows, 3)), "N": np.zeros((self.n_rows, 3))}
        cage = np.asarray(cage_positions, dtype=np.float64)
        for stage in self.positions:
            self._run(stage, values["P"], cage if stage.source == "CAGE" else values["P"])
        if not self.normals:
            return values["P"][self.position_rows], None
        k = self.base.level
        level_positions = cage if k == 0 else values["P"][self.positions[k - 1].row_of]
        base = np.asarray(base_normals(level_positions), dtype=np.float64)
        if self.base.stored_rows is not None:
            start, stop = self.base.stored_rows
            values["N"][start:stop] = base[self.base.mesh_vertex]
        for stage in self.normals:  # a stage shared with level 1's positions reads the base
            source = values["N"] if stage.source == "ROWS" else base
            self._run(stage, values["N"], source, normalized=True)
        return values["P"][self.position_rows], values["N"][self.normal_rows]

    def _run(self, stage, out, source, normalized=False):
        """Fill a stage's rows of ``out``: its blocks, the combines, the finish."""
        for block in stage.blocks:
            rows = slice(block.start, block.stop)
            total = np.zeros((block.stop - block.start, 3))
            for j in range(block.width):
                total += self.weights[j, rows, None] * source[self.cols[j, rows]]
            out[rows] = normalize(total) if normalized and block.final else total
        for start, stop, offset in stage.combines:
            out[start:stop] += out[start + offset:stop + offset]
        if normalized and stage.finish is not None:
            out[stage.finish[0]:stage.finish[1]] = normalize(out[stage.finish[0]:stage.finish[1]])


def level_sharp_edges(plan, depth):
    """The sharp edges of the whole mesh's level ``depth``: the children of sharp edges.

    Parameters
    ----------
    plan : Plan
    depth : int
        0 = the cleaned input mesh.

    Returns
    -------
    (E_depth,) bool or None
        In the order of that level's ``Topology.edges``; None without sharp edges.
    """
    if plan.sharp is None:
        return None
    cut = sharp_half_edges(plan.base, plan.cleaned.vertex_origin, plan.input_sharp)
    sharp = np.zeros(plan.base.n_edges, dtype=bool)
    sharp[plan.base.corner_edge[cut]] = True
    for level in plan.levels[:depth]:  # each edge's two halves first, then the inner edges
        inner = level.topology.n_edges - 2 * sharp.size
        sharp = np.concatenate([np.repeat(sharp, 2), np.zeros(inner, dtype=bool)])
    return sharp


def _stable_order(rows, n_rows):
    """``np.argsort(rows, kind='stable')`` as radix sorts of 16 bits at a time (linear)."""
    order = np.argsort((rows & 0xFFFF).astype(np.uint16), kind="stable")
    if n_rows > 1 << 16:
        order = order[np.argsort((rows[order] >> 16).astype(np.uint16), kind="stable")]
    return order


def _common_width(table):
    """The smallest width that all but :data:`SMALL_GROUP` of a table's rows fit in (>= 1)."""
    counts = np.sort(table.entry_counts())
    if counts.size == 0:
        return 1
    return max(1, int(counts[min(counts.size - 1, int((1 - SMALL_GROUP) * counts.size))]))


def _block_widths(sorted_counts):
    """The width of every row's block, for rows sorted by entry count.

    Each distinct count is a block, except groups with fewer than
    :data:`SMALL_GROUP` of the rows or :data:`MIN_BLOCK_ROWS` rows, which join
    the next wider block (their extra slots get weight 0).  The widest group
    always keeps its own width.
    """
    n = sorted_counts.size
    if n == 0:
        return sorted_counts
    values, starts = np.unique(sorted_counts, return_index=True)
    sizes = np.diff(np.append(starts, n))
    width = np.empty(values.size, dtype=INDEX)
    current = values[-1]
    for g in range(values.size - 1, -1, -1):
        if sizes[g] >= max(SMALL_GROUP * n, MIN_BLOCK_ROWS) or g == values.size - 1:
            current = values[g]
        width[g] = current
    return np.repeat(width, sizes)


__all__ = ["GatherProgram", "Stage", "Block", "BaseNormals", "level_sharp_edges"]
