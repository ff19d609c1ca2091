"""A one-line notice on stderr while a compiled kernel is first built (docs/model.md, "Speed").

numba compiles a kernel on its first call in an environment and caches it on disk; later
processes load it in under a second. :func:`announce` wraps such a first call: if it is still
running after :data:`PATIENCE` seconds (a compilation, not a cache load), one line says what is
happening and about how long it takes. A process prints the notice once, however many kernels
it then compiles. The module imports nothing of feeddrive.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["PATIENCE", "PATIENCE_CACHED", "announce", "in_cache", "message"]

#: seconds a first call may take before it is announced (loading numba's cache takes < 1 s)
PATIENCE = 1.5
#: the same where numba's cache holds the kernel already (a load, unless the cache is stale:
#: loading several kernels on a busy machine can outlast PATIENCE)
PATIENCE_CACHED = 10.0
_SEEN: set[str] = set()
_TOLD: list[bool] = []  # not empty once the notice is printed
_LOCK = threading.Lock()


def message(kernel: str, seconds: int) -> str:
    """The notice for ``kernel``, about ``seconds`` to compile."""
    return (f"compiling feeddrive's kernels, once: about {seconds} s ({kernel}; "
            "later runs load them from numba's cache)")


def in_cache(dispatcher) -> bool:
    """Whether numba's on-disk cache has an index for ``dispatcher`` (a numba function
    compiled with ``cache=True``): its first call then loads rather than compiles. False
    where that cannot be told."""
    try:
        return os.path.exists(dispatcher._cache._cache_file._index_path)
    except AttributeError:  # not a caching dispatcher, or numba's internals moved
        return False


@contextmanager
def announce(kernel: str, seconds: int, cached: bool = False) -> Iterator[None]:
    """Around a call of ``kernel``: its first in this process prints :func:`message` on
    stderr if it outlasts :data:`PATIENCE` (:data:`PATIENCE_CACHED` where it is ``cached``)
    and no notice was printed yet; later calls pass straight through."""
    with _LOCK:
        first = kernel not in _SEEN
        _SEEN.add(kernel)
    if not first:
        yield
        return

    def tell() -> None:
        with _LOCK:
            if _TOLD:
                return
            _TOLD.append(True)
        print(message(kernel, seconds), file=sys.stderr, flush=True)

    timer = threading.Timer(PATIENCE_CACHED if cached else PATIENCE, tell)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
