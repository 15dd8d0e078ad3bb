"""Seconds per phase, for benchmarks and the ``timings`` arguments."""

import time


class Clock:
    """Adds the time spent in ``with clock("phase"):`` blocks to a dict.

    With ``timings=None`` the blocks cost nothing and nothing is recorded.
    Blocks of one clock must not be nested.
    """

    def __init__(self, timings=None):
        self.timings = timings

    def __call__(self, phase):
        self.phase = phase
        return self

    def __enter__(self):
        if self.timings is not None:
            self.start = time.perf_counter()

    def __exit__(self, *exc):
        if self.timings is not None:
            self.timings[self.phase] = (self.timings.get(self.phase, 0.0)
                                        + time.perf_counter() - self.start)


#: A clock that records nothing (the default of the schemes' ``refine``).
NO_CLOCK = Clock()
