"""The compiled kernels' registering decorator, and the one step that compiles what it
registered: shared by the analysis kernel (``feeddrive.analysis._kernel``) and the simulator's
(``feeddrive.timedomain._kernel``).

Every function of a kernel that runs compiled is marked where it is defined:
``@compiled`` (numba compiles it apart), ``@compiled(inline=True)`` (numba inlines it into its
callers: the arithmetic of one frequency or one sample, which LLVM would not inline across
numba's functions) or ``@compiled(parallel=True)`` (a driver with ``prange``). Importing a
kernel compiles nothing and imports no numba: the functions stay plain Python until
:func:`build` makes each of the given modules' a numba function (``cache=True``: compiled
once, then loaded from numba's cache) and rebinds every module's name for it, so that a
compiled function calls compiled ones. :func:`build` also binds the two late names:
``_prange`` (numba's ``prange``) and ``_dgeev`` (LAPACK's, by a named symbol so that the kernel
can be cached).

numba's cache is keyed by each function's own file, not by the constants it reads from
another (the layouts of ``analysis/_kernel/_layout.py``): :func:`build` therefore clears a
kernel's cache whenever a digest of every file it is made of changes
(:data:`feeddrive._compiling.SOURCES`).

This module imports nothing of either kernel.
"""

from __future__ import annotations

import types
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from ._compiling import SOURCES, digest

__all__ = ["OPTIONS", "REGISTRY", "build", "compiled"]

#: numba's options for every analysis kernel function (the simulator's: cache and nogil only,
#: so that its loop rounds as the numpy loop does)
OPTIONS: dict[str, Any] = dict(cache=True, nogil=True, error_model="numpy",
                               fastmath={"contract"})
#: plain function -> its extra numba options, in the order they were registered
REGISTRY: dict[Callable, dict[str, Any]] = {}


def compiled(fn: Callable | None = None, *, inline: bool = False, parallel: bool = False):
    """Mark ``fn`` to be compiled by :func:`build` (``inline``: into its callers;
    ``parallel``: a driver with ``prange``). Returns ``fn`` itself."""
    extra: dict[str, Any] = {"inline": "always"} if inline else {}
    if parallel:
        extra["parallel"] = True

    def register(f: Callable) -> Callable:
        REGISTRY[f] = extra
        return f

    return register(fn) if fn is not None else register


def _late_names() -> dict[str, Any]:
    """``_prange`` and ``_dgeev`` as compiled code sees them."""
    import llvmlite.binding as llvm
    import numba
    from numba import types as nb_types
    from numba.extending import get_cython_function_address

    llvm.add_symbol("feeddrive_dgeev",
                    get_cython_function_address("scipy.linalg.cython_lapack", "dgeev"))
    return {"_prange": numba.prange,
            "_dgeev": nb_types.ExternalFunction("feeddrive_dgeev",
                                                nb_types.void(*([nb_types.voidptr] * 14)))}


def _fresh_cache(dispatchers: Iterable[Any], group: str) -> None:
    """Remove ``group``'s cached compilations where they were made from other sources than
    these (a digest file beside them says which)."""
    stamp_text = digest(group)
    for folder in {Path(d._cache._cache_path) for d in dispatchers
                   if getattr(getattr(d, "_cache", None), "_cache_path", None)}:
        stamp = folder / f"feeddrive-{group}.sha256"
        try:
            if stamp.exists() and stamp.read_text() == stamp_text:
                continue
            prefixes = tuple(f"{p.stem}." for p in SOURCES[group])
            for f in folder.iterdir():
                if f.name.startswith(prefixes) and f.suffix in (".nbi", ".nbc"):
                    f.unlink()
            folder.mkdir(parents=True, exist_ok=True)
            stamp.write_text(stamp_text)
        except OSError:  # a cache that cannot be written: numba then compiles each process
            pass


def build(modules: Iterable[types.ModuleType], group: str = "analysis",
          options: dict[str, Any] | None = None) -> dict[Callable, Any]:
    """Compile (lazily: at each function's first call) every function registered in
    ``modules``, and rebind, in each of them, every name bound to one of them, and the late
    names; ``group`` the kernel they make ("analysis" or "timedomain"), whose stale cache is
    cleared; ``options`` numba's for them (default :data:`OPTIONS`). Returns plain function
    -> numba function."""
    import numba

    modules = tuple(modules)
    names = {m.__name__ for m in modules}
    options = OPTIONS if options is None else options
    jitted = {f: numba.njit(**options, **extra)(f) for f, extra in REGISTRY.items()
              if f.__module__ in names}
    late = _late_names()
    for module in modules:
        space = vars(module)
        for name, value in list(space.items()):
            if name in late:
                space[name] = late[name]
            elif isinstance(value, types.FunctionType) and value in jitted:
                space[name] = jitted[value]
    _fresh_cache(jitted.values(), group)
    return jitted
