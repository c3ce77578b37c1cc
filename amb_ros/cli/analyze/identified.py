"""The identification of a run kept in its folder (``RUN/identified.json``), so that the
report after ``amb-analyze identify`` (the commissioning's order: sensitivity, identify,
report) shows that identification instead of fitting the loop again.

It is kept with a key of everything the fit depends on: the run's config (as read
from its params.yaml, or as a caller changed it), its params.yaml and its bag's files
(size and modification time), the arguments (coherence, speed, delays tried) and
amb_ros's own source. Any change of one of them makes it stale, and the
identification is made again (and kept again).
"""
import functools
import hashlib
import json
import os

NAME = 'identified.json'


@functools.lru_cache(maxsize=1)
def _source_stamp():
    """A hash of every Python file of the amb_ros package (about 10 ms, once)."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    h = hashlib.sha256()
    for d, dirs, files in sorted(os.walk(root)):
        dirs.sort()
        for f in sorted(files):
            if f.endswith('.py'):
                with open(os.path.join(d, f), 'rb') as fh:
                    h.update(f.encode() + b'\0' + fh.read())
    return h.hexdigest()


def key_of(run, bag, args, cfg):
    """The key of an identification of ``run`` from ``bag`` (its folder) with ``args``
    (coherence, speed, delays tried) and the run's config ``cfg``, or None when an input
    cannot be read."""
    h = hashlib.sha256(_source_stamp().encode())
    h.update(json.dumps(cfg, sort_keys=True, default=repr).encode())
    try:
        paths = [os.path.join(run, 'params.yaml')] + sorted(
            os.path.join(bag, f) for f in os.listdir(bag))
        for p in paths:
            st = os.stat(p)
            h.update(('%s %d %d\n' % (os.path.abspath(p), st.st_size, st.st_mtime_ns)).encode())
    except OSError:
        return None
    h.update(repr(tuple(args)).encode())
    return h.hexdigest()


def _encode(out):
    return dict(out, fit=[dict(p, **{k: [p[k].real, p[k].imag] for k in
                                     ('measured', 'identified', 'model')}) for p in out['fit']])


def _decode(out):
    return dict(out, fit=[dict(p, **{k: complex(*p[k]) for k in
                                     ('measured', 'identified', 'model')}) for p in out['fit']])


def load(run, key):
    """The identification kept in ``run`` under ``key``, or None (none kept, another key,
    an unreadable file)."""
    if key is None:
        return None
    path = os.path.join(run, NAME)
    try:
        with open(path) as f:
            kept = json.load(f)
        if kept.get('key') != key:
            return None
        return dict(_decode(kept['identification']), run=run, reused=path)
    except (OSError, ValueError, KeyError, TypeError):
        return None


def keep(run, key, out):
    """Keep the identification ``out`` in ``run`` under ``key`` (written whole, or not at
    all: a folder that cannot be written keeps nothing)."""
    if key is None:
        return
    path = os.path.join(run, NAME)
    try:
        with open(path + '.tmp', 'w') as f:
            json.dump({'key': key, 'identification': _encode(out)}, f, allow_nan=False)
        os.replace(path + '.tmp', path)
    except (OSError, ValueError, TypeError):
        try:
            os.unlink(path + '.tmp')
        except OSError:
            pass
