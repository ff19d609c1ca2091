"""A one-line notice on stderr while a compiled kernel is first built (docs/performance.md).

numba compiles a kernel on its first call in an environment and caches it on disk; later
processes load it in under a second. :func:`announce` wraps such a first call: if it is still
being compiled after :data:`PATIENCE` seconds (the numba function holds no new compilation
yet: neither compiled nor loaded from the cache), one line says what is happening and about
how long it takes. A process prints the notice once, however many kernels
it then compiles. The module imports nothing of feeddrive.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["PATIENCE", "announce", "message"]

#: seconds a first call may take before it is announced (loading numba's cache takes < 1 s)
PATIENCE = 1.5
_SEEN: set[str] = set()
_TOLD: list[bool] = []  # not empty once the notice is printed
_LOCK = threading.Lock()


def message(kernel: str, seconds: int) -> str:
    """The notice for ``kernel``, about ``seconds`` to compile."""
    return (f"compiling feeddrive's kernels, once: about {seconds} s ({kernel}; "
            "later runs load them from numba's cache)")


def _compiled_count(dispatcher) -> int | None:
    """How many compilations ``dispatcher`` (a numba function) holds; None where that cannot
    be told."""
    try:
        return len(dispatcher.overloads)
    except (AttributeError, TypeError):
        return None


@contextmanager
def announce(kernel: str, seconds: int, dispatcher=None) -> Iterator[None]:
    """Around a call of ``kernel`` (the numba function ``dispatcher``): its first in this
    process prints :func:`message` on stderr if, after :data:`PATIENCE` seconds, it is still
    being compiled (``dispatcher`` holds no new compilation yet: a long run of code loaded
    from the cache is not announced) and no notice was printed yet; later calls pass straight
    through."""
    with _LOCK:
        first = kernel not in _SEEN
        _SEEN.add(kernel)
    if not first:
        yield
        return
    before = _compiled_count(dispatcher)

    def tell() -> None:
        now = _compiled_count(dispatcher)
        if before is not None and now is not None and now > before:
            return  # compiled or loaded already: what runs now is the kernel itself
        with _LOCK:
            if _TOLD:
                return
            _TOLD.append(True)
        print(message(kernel, seconds), file=sys.stderr, flush=True)

    timer = threading.Timer(PATIENCE, tell)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
