"""Keep numba's on-disk cache of a compiled function in step with the files it inlines.

numba keys a cached function (`njit(cache=True)`) on its own source file's time
stamp and size only. A function that calls compiled functions of other files, or
reads their module-level constants, holds their code in its cached machine code,
so after an edit of one of those files it would go on running the old code:
a broken wave kernel could pass the tests through a stale `stepper.advance`.
`depends_on(function, *callees)` records a digest of the sources involved beside
the function's cache and empties that cache (numba's own `flush`) when the digest
differs, so the next call compiles afresh. The check runs once, at import. Code that numba
compiles at once and caches under a key of its own (the passive-force cfunc, whose key holds its
closure's values) puts `source_stamp(callee)`, a digest of the same recorded files, in its key.
"""

from __future__ import annotations

import hashlib
import inspect
import sys
import types
from pathlib import Path

#: the source files each guarded compiled function inlines, its own included (transitively)
_FILES: dict[object, frozenset] = {}


def _files_of(thing) -> frozenset:
    """The source files whose code or constants `thing` brings into a caller: a module's file, or a
    function's module's file together with the files it was declared to depend on."""
    if isinstance(thing, types.ModuleType):
        return frozenset([Path(inspect.getfile(thing)).resolve()])
    own = _FILES.get(thing)
    if own is not None:
        return own
    py = getattr(thing, "py_func", thing)
    return frozenset([Path(inspect.getfile(sys.modules[py.__module__])).resolve()])


def digest(files) -> str:
    """sha256 over the files' names and bytes, in a fixed order."""
    h = hashlib.sha256()
    for f in sorted(files):
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def depends_on(function, *callees) -> bool:
    """Declare that the cached dispatcher `function` inlines `callees` (compiled functions, or the
    modules whose constants it reads) and empty its disk cache if any of their sources changed since
    it was cached. Returns whether the cache was emptied. Without a cache (cache=False, or no source
    to read) it only records the files, for the functions that call this one."""
    files = _files_of(function) | frozenset().union(*(_files_of(c) for c in callees))
    _FILES[function] = files
    cache = getattr(function, "_cache", None)
    path = getattr(cache, "_cache_path", None)
    base = getattr(getattr(cache, "_impl", None), "filename_base", None)
    if path is None or base is None or not hasattr(cache, "flush"):
        return False
    try:
        now = digest(files)
    except OSError:  # a source file gone (an install without .py files): leave the cache as numba keeps it
        return False
    stamp = Path(path) / f"{base}.sources"
    try:
        if stamp.read_text() == now:
            return False
    except OSError:
        pass
    cache.flush()  # numba's own: the index emptied, so the next call compiles and caches afresh
    try:
        stamp.write_text(now)
    except OSError:  # a read-only cache folder: numba itself will not cache there either
        pass
    return True


def source_stamp(function) -> int:
    """A 62-bit digest of the source files `function` brings into a caller (itself and what
    depends_on recorded for it). Raises OSError when a source cannot be read."""
    try:
        files = _files_of(function)
    except TypeError as exc:  # inspect finds no file (an install without .py files)
        raise OSError(str(exc)) from None
    return int(digest(files)[:16], 16) >> 2
