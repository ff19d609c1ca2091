"""What a first run does about feeddrive's compiled kernels (docs/performance.md).

numba compiles a kernel on its first call in an environment and caches it on disk; later
processes load it in under a second. Compiling takes one to two minutes, while the numpy stages,
which the kernels reproduce (and are tested against), answer a few thousand designs or a few
circular tests in seconds. So, by default (``FEEDDRIVE_COMPILE=background``):

- a batch small enough for numpy (:func:`compile_later`) whose kernels are not yet compiled
  in this environment runs the numpy path, and one process in the background
  (``python -m feeddrive._warmup``) compiles every kernel into numba's cache and then leaves a
  marker (:func:`ready`); one line on stderr says so. The results are the same certified
  numbers; the next runs use the kernels;
- a larger batch compiles in the foreground, as does every run with
  ``FEEDDRIVE_COMPILE=foreground``: :func:`announce` wraps such a first call and, if it is
  still being compiled after :data:`PATIENCE` seconds, one line says what is happening and
  about how long it takes.

A process prints one such notice, however many kernels it then compiles. The module imports
nothing of feeddrive.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["MODE", "PATIENCE", "SOURCES", "STALE_SECONDS", "announce", "before_workers",
           "compile_later", "digest", "mark_ready", "marker_folder", "message", "ready",
           "warming_lock"]

#: the environment variable that chooses a first run's way: "background" (the default) or
#: "foreground" (compile on the first call, as the kernels' own tests and the warm-up do)
MODE = "FEEDDRIVE_COMPILE"
#: seconds after which a warm-up that left no marker is taken for dead and started again
STALE_SECONDS = 900
_PACKAGE = Path(__file__).resolve().parent
#: each kernel group's source files, whose digest keys its markers and (for the analysis
#: kernel) the stamp that clears a stale numba cache: the kernel's own modules (but the
#: package's ``__init__``, which compiles nothing) and the constants it reads from elsewhere
#: (certify.SLACK, roots.RTOL)
SOURCES = {
    "analysis": (*sorted(p for p in (_PACKAGE / "analysis" / "_kernel").glob("*.py")
                         if p.name != "__init__.py"),
                 _PACKAGE / "analysis" / "certify.py", _PACKAGE / "analysis" / "roots.py",
                 _PACKAGE / "_compiled.py"),
    "timedomain": (_PACKAGE / "timedomain" / "_kernel.py", _PACKAGE / "_compiled.py"),
}
_READY: set[str] = set()
_DIGESTS: dict[str, str] = {}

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
        if dispatcher is not None and ready(_group_of(dispatcher)):
            return  # marked compiled into the cache: what takes its time is the load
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


def before_workers(group: str, numpy_now: bool, kernel: str, seconds: int) -> None:
    """In a process about to fork workers that each meet ``group``'s kernels (a sweep): the
    command's one notice, printed here, so that the workers, which inherit that it was
    printed, do not each print theirs. ``numpy_now``: their batches are small enough for the
    numpy stages while a background warm-up compiles (:func:`compile_later`, which says so);
    else each worker compiles ``kernel`` on its first call, about ``seconds``."""
    if ready(group) or (numpy_now and compile_later(group)):
        return
    with _LOCK:
        if _TOLD:
            return
        _TOLD.append(True)
    print(message(kernel, seconds), file=sys.stderr, flush=True)


def _group_of(dispatcher) -> str:
    """The kernel group ("analysis" or "timedomain") of a numba dispatcher, by its module."""
    module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
    return "timedomain" if module.startswith("feeddrive.timedomain") else "analysis"


def digest(group: str) -> str:
    """A digest of ``group``'s kernel sources ("analysis" or "timedomain"), with the numba and
    Python versions that a cache is made for."""
    if group not in _DIGESTS:
        try:
            numba = importlib.metadata.version("numba")
        except importlib.metadata.PackageNotFoundError:
            numba = "none"
        h = hashlib.sha256(f"{numba} {sys.version}".encode())
        for path in SOURCES[group]:
            h.update(path.read_bytes())
        _DIGESTS[group] = h.hexdigest()[:20]
    return _DIGESTS[group]


def marker_folder() -> Path | None:
    """Where the markers live: numba's cache folder when ``NUMBA_CACHE_DIR`` sets one, else the
    package's ``__pycache__`` (where numba caches the kernels); None where neither can be
    written."""
    folder = (Path(os.environ["NUMBA_CACHE_DIR"]) if os.environ.get("NUMBA_CACHE_DIR")
              else _PACKAGE / "__pycache__")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return folder if os.access(folder, os.W_OK) else None


def ready(group: str) -> bool:
    """Whether ``group``'s kernels were compiled into the cache from these sources (a marker
    left by the warm-up, or by a foreground first run)."""
    if group in _READY:
        return True
    folder = marker_folder()
    if folder is not None and (folder / f"feeddrive-ready-{group}-{digest(group)}").exists():
        _READY.add(group)
    return group in _READY


def mark_ready(group: str) -> None:
    """Leave the marker of ``group``: its kernels are in the cache."""
    _READY.add(group)
    folder = marker_folder()
    if folder is not None:
        try:
            (folder / f"feeddrive-ready-{group}-{digest(group)}").write_text("")
        except OSError:
            pass


def compile_later(group: str) -> bool:
    """Whether a call that could run either way should take the numpy path now: the mode is
    "background", ``group``'s kernels are not ready, and a background warm-up compiles them
    (started here, once, unless one is running). Says so once on stderr."""
    if os.environ.get(MODE, "background") != "background" or ready(group):
        return False
    folder = marker_folder()
    if folder is None:  # no cache to fill: compile in the foreground, as numba would anyway
        return False
    lock = warming_lock(folder)
    if _take(lock):
        try:
            subprocess.Popen([sys.executable, "-m", "feeddrive._warmup"],
                             stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, start_new_session=True,
                             env={**os.environ, MODE: "foreground"})
        except OSError:
            return False
    with _LOCK:
        if not _TOLD:
            _TOLD.append(True)
            print("feeddrive's kernels are being compiled in the background, once (about two "
                  "minutes); until then this process runs their numpy reference: the same "
                  "certified numbers, slower on large batches", file=sys.stderr, flush=True)
    return True


def warming_lock(folder: Path | None = None) -> Path | None:
    """The lock a background warm-up holds while it compiles (None without a marker
    folder); the warm-up removes it when done, so none stays behind."""
    folder = folder or marker_folder()
    if folder is None:
        return None
    return folder / f"feeddrive-warming-{digest('analysis')}-{digest('timedomain')}"


def _take(lock: Path) -> bool:
    """Create ``lock`` if no warm-up holds it (atomically: of several processes starting at
    once, one takes it); a lock older than :data:`STALE_SECONDS` is taken over."""
    try:
        if time.time() - lock.stat().st_mtime > STALE_SECONDS:
            lock.unlink()
    except OSError:
        pass
    try:
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except OSError:
        return False
    with os.fdopen(fd, "w") as f:
        f.write(str(os.getpid()))
    return True
