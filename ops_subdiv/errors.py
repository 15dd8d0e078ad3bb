"""The engine's one exception type."""


class SubdivisionError(ValueError):
    """Raised for input the engine cannot subdivide, with a user-ready message.

    The message names the problem and where it is (counts and the first
    offending indices), so the Blender side can show it as it is.
    """


def first_indices(mask_or_indices, limit=5):
    """Format the first few indices of a boolean mask or an index array.

    Parameters
    ----------
    mask_or_indices : (n,) bool or (k,) int array
    limit : int
        How many indices to list before an ellipsis.

    Returns
    -------
    str
        For example ``"3, 17, 20"`` or ``"3, 17, 20, 41, 50, ..."``.
    """
    import numpy as np

    arr = np.asarray(mask_or_indices)
    idx = np.flatnonzero(arr) if arr.dtype == bool else arr.ravel()
    text = ", ".join(str(int(i)) for i in idx[:limit])
    return text + (", ..." if idx.size > limit else "")
