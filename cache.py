"""Results kept between operator runs, so tweaking a setting is quick.

The redo panel re-runs the operator on the restored input mesh whenever the
artist changes a setting.  Two things survive between those runs:

* the **plan** (every level's stencil tables) for an input topology, scheme,
  level count and boundary rule: a deformed cage with the same faces skips
  rebuilding the tables;
* the last **result** for an input mesh (topology, positions and normal
  inputs) and every setting except the blend ones: changing only
  ``blend_factor``, ``blend_source`` or ``blend_interpolation`` reblends the
  stored normals instead of subdividing again (paper §4.2).

Keys are content hashes of the input arrays, so a changed mesh never hits a
stale entry.  The cache holds a few entries only (the newest ones), since a
plan for millions of faces takes hundreds of MB.  No Blender import.
"""

import hashlib
from collections import OrderedDict
from dataclasses import fields, is_dataclass

import numpy as np

#: Settings that only affect blending (paper §4.2), not the subdivision.
BLEND_SETTINGS = frozenset({"blend_factor", "blend_source", "blend_interpolation"})


def digest(*arrays):
    """A content hash of arrays (shape, dtype and bytes).

    SHA-256 (hardware-accelerated on current CPUs: about twice as fast as
    BLAKE2 here), shortened to 128 bits.
    """
    h = hashlib.sha256()
    for a in arrays:
        if a is None:
            h.update(b"none")
            continue
        a = np.ascontiguousarray(a)
        h.update(str((a.shape, a.dtype.str)).encode())
        h.update(a.data)
    return h.hexdigest()[:32]


def content_digest(value):
    """A content hash of nested data: dataclasses, lists, tuples, arrays, scalars.

    Used for the data carried along with a mesh (UV maps, attributes, shape
    keys, vertex groups): two inputs with the same digest write the same data.
    """
    h = hashlib.sha256()

    def feed(item):
        if isinstance(item, np.ndarray):
            h.update(digest(item).encode())
        elif is_dataclass(item) and not isinstance(item, type):
            h.update(type(item).__name__.encode())
            for f in fields(item):
                feed(getattr(item, f.name))
        elif isinstance(item, (list, tuple)):
            h.update(b"[%d" % len(item))
            for element in item:
                feed(element)
            h.update(b"]")
        else:
            h.update(repr(item).encode())
    feed(value)
    return h.hexdigest()[:32]


def topology_key(corner_verts, face_offsets, n_verts, settings, *extra):
    """Key of a plan: the faces, the vertex count, the scheme, levels and boundary
    rule, and any ``extra`` arrays the plan depends on (sharp edges, creases)."""
    return (digest(corner_verts, face_offsets, *extra), int(n_verts), settings.scheme,
            settings.levels, settings.boundary_smooth)


def result_key(topology, positions, base_normals, settings):
    """Key of a result up to its blend settings."""
    rest = tuple((f.name, getattr(settings, f.name)) for f in fields(settings)
                 if f.name not in BLEND_SETTINGS)
    return (topology, digest(positions, base_normals), rest)


class ResultCache:
    """The newest ``capacity`` plans and results, least recently used dropped first."""

    def __init__(self, capacity=2):
        self.capacity = capacity
        self._plans = OrderedDict()
        self._results = OrderedDict()
        #: how often each kind of entry was found (for tests and benchmarks)
        self.hits = {"plan": 0, "result": 0}

    def plan(self, key):
        """The stored plan for ``key``, or None."""
        return self._get(self._plans, key, "plan")

    def result(self, key):
        """The stored result for ``key``, or None."""
        return self._get(self._results, key, "result")

    def store(self, plan_key, result_key_, result):
        """Keep a result and its plan."""
        self._put(self._plans, plan_key, result.plan)
        self._put(self._results, result_key_, result)

    def clear(self):
        self._plans.clear()
        self._results.clear()

    def __len__(self):
        return len(self._results)

    def _get(self, table, key, kind):
        value = table.get(key)
        if value is not None:
            table.move_to_end(key)
            self.hits[kind] += 1
        return value

    def _put(self, table, key, value):
        table[key] = value
        table.move_to_end(key)
        while len(table) > self.capacity:
            table.popitem(last=False)
