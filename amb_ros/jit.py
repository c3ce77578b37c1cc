"""One source for the Python stations and the compiled loop.

A formula of the loop (a magnet pair's force, a law's update, a trip rule) is written
once, as plain arithmetic on floats and on rows of floats, and marked ``@jitable``:
the Python stations call it as it is, and numba compiles it into the kernels
(``model.kernels``, ``engine.loop_kernel``) where compiled code calls it
(``numba.extending.register_jitable``). ``jitable`` returns the function unchanged and
does not import numba, so that a Python-only run never loads it; ``compiled`` (used by
the kernel modules alone) imports numba, registers every function marked so far and
returns its argument compiled and cached on disk. With ``NUMBA_DISABLE_JIT=1`` the
kernels are the same source run as Python: the reference of the compiled run.

numba's disk cache judges a compiled function by its own file: an edit of a function it
calls in another file would leave stale machine code in the cache. ``compiled`` has
numba stamp each entry with a hash of every file the function reaches through the
functions it calls (``sources``), so an edit anywhere in that set compiles anew.
"""
from __future__ import annotations

import functools
import hashlib
import inspect
import os
import types
from typing import Callable, Union

import numpy as np

# a row of floats: a Python list in the stations, a numpy array in the compiled loop
Row = Union[list, np.ndarray]

_MARKED = []                  # functions marked before numba was imported
_NUMBA = None                 # the numba module once ``compiled`` imported it


def jitable(f: Callable = None, *, inline: bool = False) -> Callable:
    """Mark ``f`` (arithmetic numba can compile) as callable from compiled code; returns
    ``f`` itself. ``@jitable(inline=True)``: numba inlines it where it is called
    (``register_jitable(inline='always')``), for a small loop the hot path calls with
    arrays, whose call costs more than its arithmetic."""
    if f is None:
        return lambda g: jitable(g, inline=inline)
    f._amb_jitable = True
    f._amb_inline = inline
    if _NUMBA is not None:
        _register(f)
    else:
        _MARKED.append(f)
    return f


def _register(f):
    from numba.extending import register_jitable
    if f._amb_inline:
        register_jitable(inline='always')(f)
    else:
        register_jitable(f)


def available() -> bool:
    """True when numba imports (the kernels then compile on first use, or load from the
    cache)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def _numba():
    global _NUMBA
    if _NUMBA is None:
        import numba
        _NUMBA = numba
        for f in _MARKED:
            _register(f)
        _MARKED.clear()
    return _NUMBA


def _callees(f):
    """The marked or compiled functions that ``f``'s code names as globals."""
    out = []
    codes = [f.__code__]
    while codes:
        code = codes.pop()
        codes.extend(c for c in code.co_consts if isinstance(c, types.CodeType))
        for name in code.co_names:
            g = f.__globals__.get(name)
            g = getattr(g, 'py_func', g)             # a numba dispatcher's Python function
            if isinstance(g, types.FunctionType) and g is not f and (
                    getattr(g, '_amb_jitable', False) or getattr(g, '_amb_compiled', False)):
                out.append(g)
    return out


def _names(f):
    """Every global name ``f``'s code (and its nested code) reads."""
    out, codes = set(), [f.__code__]
    while codes:
        code = codes.pop()
        codes.extend(c for c in code.co_consts if isinstance(c, types.CodeType))
        out.update(code.co_names)
    return out


@functools.lru_cache(maxsize=None)
def _imports(path):
    """{name: file} of the names a module file imports with ``from amb_ros.X import``
    (numba freezes such constants into the machine code: their file is a source too)."""
    import ast
    import importlib.util
    with open(path) as fh:
        tree = ast.parse(fh.read())
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or '').startswith('amb_ros'):
            spec = importlib.util.find_spec(node.module)
            if spec is not None and spec.origin:
                for a in node.names:
                    out[a.asname or a.name] = os.path.abspath(spec.origin)
    return out


def sources(f: Callable) -> list[str]:
    """The sorted files of ``f``, of every marked or compiled function it reaches, and of
    the modules the constants they read come from."""
    seen, todo, files = set(), [f], set()
    while todo:
        g = todo.pop()
        if id(g) in seen:
            continue
        seen.add(id(g))
        path = os.path.abspath(inspect.getfile(g))
        files.add(path)
        imported = _imports(path)
        for name in _names(g):
            value = g.__globals__.get(name)
            if name in imported and isinstance(value, (bool, int, float, tuple)):
                files.add(imported[name])
        todo.extend(_callees(g))
    return sorted(files)


def _stamp(files):
    h = hashlib.sha256()
    for path in files:
        st = os.stat(path)
        h.update(path.encode())
        h.update(_file_hash(path, st.st_mtime_ns, st.st_size))
    return h.hexdigest()


@functools.lru_cache(maxsize=None)
def _file_hash(path, mtime_ns, size):
    """A file's sha256, read once per version of it (numba asks for every kernel's stamp
    as it loads, and the kernels share most of their files)."""
    with open(path, 'rb') as fh:
        return hashlib.sha256(fh.read()).digest()


def _locators():
    """numba's cache locators (a user's NUMBA_CACHE_DIR, the package's __pycache__, the
    user's cache), each stamping its entries with the hash of ``sources``: made once,
    as attributes of this module, where numba's ``CACHE_LOCATOR_CLASSES`` finds them."""
    from numba.core import caching

    names = []
    for base in (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
                 caching.UserWideCacheLocator):
        class Locator(base):
            @classmethod
            def from_function(cls, py_func, py_file):
                self = super().from_function(py_func, py_file)
                if self is not None:
                    self._amb_files = sources(py_func)
                return self

            def get_source_stamp(self):
                return _stamp(self._amb_files)
        name = 'OneSource' + base.__name__
        Locator.__name__ = Locator.__qualname__ = name
        globals()[name] = Locator
        names.append(__name__ + '.' + name)
    return ','.join(names)


_LOCATORS = None


def cache_ready(fs) -> bool:
    """False when one of the compiled functions ``fs`` has no up-to-date entry in numba's
    disk cache yet (its first call then compiles it: about a minute on a small machine,
    once); True without numba. Asked as numba asks when it loads: the index's source
    stamp (``compiled``'s hash of the files, not their modification times, which a
    checkout changes alone) against the files'."""
    for f in fs:
        try:
            load_index = f._cache._cache_file._load_index
        except AttributeError:            # numba missing, or another numba: not ours to say
            return True
        try:
            if not load_index():
                return False
        except Exception:                 # noqa: BLE001 - an unreadable index: numba compiles
            return False
    return True


def compiled(f: Callable) -> Callable:
    """``f`` compiled by numba (nopython, cached on disk, its entries stamped with the
    hash of ``sources(f)``), or ``f`` itself without numba."""
    global _LOCATORS
    if not available():
        return f
    numba = _numba()
    f._amb_compiled = True
    if _LOCATORS is None:
        _LOCATORS = _locators()
    before = numba.config.CACHE_LOCATOR_CLASSES
    numba.config.CACHE_LOCATOR_CLASSES = _LOCATORS
    try:
        return numba.njit(cache=True, nogil=True, fastmath=False, error_model='python')(f)
    finally:
        numba.config.CACHE_LOCATOR_CLASSES = before
