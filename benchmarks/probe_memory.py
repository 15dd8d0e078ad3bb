"""How long a fresh large array takes to fill, after pauses of the process.

On this project's virtual machine, memory a process frees is handed back to the host
within about a second (the guest reports free pages), and touching it again costs a
host page fault per page: 20-40x slower than memory the guest kept.  numpy's large
arrays come from ``mmap`` and go back with ``munmap`` when freed, so a run after a
pause (an artist's next click, the next case of a benchmark) pays that price for
every array it makes.  Bare-metal machines do not do this.

The probe fills a fresh 1 GiB array after pauses of 0 to 5 seconds.  Run it as is,
then with glibc told to keep freed memory in the process, which is what an
allocator that caches memory (or a machine without the effect) gives::

    .venv/bin/python benchmarks/probe_memory.py
    GLIBC_TUNABLES=glibc.malloc.mmap_threshold=4294967295:glibc.malloc.trim_threshold=68719476736 \\
        .venv/bin/python benchmarks/probe_memory.py

Speed is measured by scripts like this one only; the tests never time anything.
"""

import os
import time

import numpy as np

GIB = 2**30


def fill_seconds():
    start = time.perf_counter()
    a = np.ones(GIB // 8)
    seconds = time.perf_counter() - start
    del a
    return seconds


def main():
    tunables = os.environ.get("GLIBC_TUNABLES")
    print(f"numpy {np.__version__}; GLIBC_TUNABLES={tunables or '(unset)'}")
    fill_seconds()  # the process's first GiB, once
    for pause in (0.0, 0.5, 1.0, 2.0, 3.0, 5.0, 0.0, 3.0):
        time.sleep(pause)
        seconds = fill_seconds()
        print(f"after a {pause:.1f} s pause: a fresh 1 GiB array filled in {seconds:.3f} s "
              f"({1 / seconds:.2f} GiB/s)")


if __name__ == "__main__":
    main()
