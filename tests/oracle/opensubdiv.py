"""OpenSubdiv as the tests' oracle: refined and limit positions and limit tangents.

The add-on is numpy only; this oracle serves the tests alone.  ``osd_limit.cpp``
(beside this file) links Debian's ``libosd-dev`` (OpenSubdiv 3.5) and runs
``Far::TopologyRefiner::RefineUniform`` and ``Far::PrimvarRefiner::Limit``.  It is
compiled on first use into a cache folder under the temporary directory, named
after the hash of its source, so an edit compiles it again and a re-run does not.

A test that needs it and cannot build it fails (it is never skipped) with a
message saying to run ``bash tools/setup_oracle.sh``, which installs the compiler
and the library.

OpenSubdiv numbers the refined vertices in its own order, so :func:`limit`
matches them to the engine's by their refined positions (which the engine's own
tests hold to Blender's and OpenSubdiv's refinement).
"""

import hashlib
import os
import shutil
import subprocess
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.join(HERE, "osd_limit.cpp")
SETUP = "bash tools/setup_oracle.sh"


class OracleMissing(RuntimeError):
    """The oracle could not be built (no compiler or no OpenSubdiv)."""


def _fail(what, detail=""):
    raise OracleMissing(
        f"the OpenSubdiv oracle {what}: run `{SETUP}` (it installs g++ and Debian's "
        f"libosd-dev){': ' + detail.strip() if detail else ''}")


def executable():
    """Path of the compiled oracle, built on first use (cached by the source's hash)."""
    with open(SOURCE, "rb") as f:
        tag = hashlib.sha256(f.read()).hexdigest()[:16]
    folder = os.path.join(tempfile.gettempdir(), "subdivision_shading_oracle", tag)
    exe = os.path.join(folder, "osd_limit")
    if os.path.exists(exe):
        return exe
    compiler = shutil.which("g++") or shutil.which("c++")
    if compiler is None:
        _fail("needs a C++ compiler")
    if not os.path.exists("/usr/include/opensubdiv/far/primvarRefiner.h"):
        _fail("needs OpenSubdiv's headers (/usr/include/opensubdiv)")
    os.makedirs(folder, exist_ok=True)
    partial = exe + f".{os.getpid()}.part"
    run = subprocess.run([compiler, "-O2", "-std=c++14", SOURCE, "-o", partial, "-losdCPU"],
                         capture_output=True, text=True)
    if run.returncode != 0:
        _fail("did not compile", run.stderr[-2000:])
    os.replace(partial, exe)  # atomic: parallel test runs never see half a file
    return exe


def run_oracle(positions, corner_verts, face_offsets, scheme, levels, boundary_smooth="ALL",
               creases=None, corners=None):
    """OpenSubdiv's refinement and limit, in OpenSubdiv's vertex order.

    Parameters
    ----------
    positions, corner_verts, face_offsets
        The input mesh, as for ``ops_subdiv.subdivide``.
    scheme : {'CATMULL_CLARK', 'LOOP'}
    levels : int
    boundary_smooth : {'ALL', 'PRESERVE_CORNERS'}
        ``VTX_BOUNDARY_EDGE_ONLY`` or ``VTX_BOUNDARY_EDGE_AND_CORNER``.
    creases : ((S, 2) int, (S,) float), optional
        Crease edges and their sharpness (OpenSubdiv's units; 10 is infinite).
    corners : ((K,) int, (K,) float), optional
        Vertices with a corner sharpness.

    Returns
    -------
    dict of (V', 3) float64
        ``refined``, ``limit``, ``tan1``, ``tan2``.
    """
    p = np.asarray(positions, dtype=np.float64)
    cv, fo = np.asarray(corner_verts), np.asarray(face_offsets)
    lines = [f"{1 if scheme == 'LOOP' else 0} {1 if boundary_smooth == 'PRESERVE_CORNERS' else 0} "
             f"{levels} {p.shape[0]} {fo.size - 1}"]
    lines += [" ".join(repr(float(x)) for x in row) for row in p]
    lines.append(" ".join(str(int(s)) for s in np.diff(fo)))
    lines.append(" ".join(str(int(c)) for c in cv))
    pairs, sharp = creases if creases is not None else (np.zeros((0, 2), int), np.zeros(0))
    lines.append(str(len(sharp)))
    lines += [f"{int(a)} {int(b)} {float(s)!r}" for (a, b), s in zip(np.reshape(pairs, (-1, 2)), sharp)]
    verts, vsharp = corners if corners is not None else (np.zeros(0, int), np.zeros(0))
    lines.append(str(len(vsharp)))
    lines += [f"{int(v)} {float(s)!r}" for v, s in zip(verts, vsharp)]
    run = subprocess.run([executable()], input="\n".join(lines) + "\n", capture_output=True,
                         text=True)
    if run.returncode != 0:
        raise RuntimeError(f"the OpenSubdiv oracle failed ({run.returncode}): {run.stderr}")
    out = run.stdout.split("\n", 1)
    n = int(out[0])
    values = np.array(out[1].split(), dtype=np.float64).reshape(n, 4, 3)
    return {"refined": values[:, 0], "limit": values[:, 1], "tan1": values[:, 2],
            "tan2": values[:, 3]}


def match(ours, theirs, tolerance=1e-9):
    """For every row of ``ours``, the row of ``theirs`` at the same point.

    Parameters
    ----------
    ours, theirs : (n, 3) float
        The same points in two orders (refined positions).
    tolerance : float
        Largest distance, relative to the bounding box, of a matched pair.

    Returns
    -------
    (n,) int

    Raises
    ------
    AssertionError
        If the two sets are not the same points.
    """
    ours, theirs = np.asarray(ours), np.asarray(theirs)
    assert ours.shape == theirs.shape, (ours.shape, theirs.shape)
    scale = max(float(np.ptp(ours, axis=0).max()), 1e-300)
    # sort both along a generic direction, then look for each point in a window
    direction = np.array([0.5773502691896258, 0.5773502691896258, 0.5773502691896258])
    direction += np.array([0.0123, -0.0456, 0.0789])
    key_o, key_t = ours @ direction, theirs @ direction
    order = np.argsort(key_t)
    sorted_keys = key_t[order]
    lo = np.searchsorted(sorted_keys, key_o - 2 * tolerance * scale, side="left")
    hi = np.searchsorted(sorted_keys, key_o + 2 * tolerance * scale, side="right")
    out = np.full(ours.shape[0], -1)
    best = np.full(ours.shape[0], np.inf)
    for offset in range(int((hi - lo).max(initial=0))):
        j = np.minimum(lo + offset, theirs.shape[0] - 1)
        ok = lo + offset < hi
        d = np.linalg.norm(theirs[order[j]] - ours, axis=1)
        better = ok & (d < best)
        out[better], best[better] = order[j][better], d[better]
    assert np.all(best <= tolerance * scale), (
        f"{int(np.sum(best > tolerance * scale))} refined vertices have no counterpart in "
        f"OpenSubdiv's refinement (largest distance {best.max() / scale:.2e} of the size)")
    assert np.unique(out).size == out.size, "two vertices matched the same OpenSubdiv vertex"
    return out
