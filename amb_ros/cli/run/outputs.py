"""What every part of amb-run shares: its exit codes, the run folder (checked before
anything is created, removed again on a failure), the validated params file and
JSON without NaN."""
import math
import os
from pathlib import Path

from amb_ros.config import ConfigError


EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_TRIPPED = 0, 1, 2, 3
# what a run writes before its bag has any message: the run folder's params.yaml, the
# summaries and the four plots; the bag's first chunk, index and metadata beside its
# reserve (bag.RESERVE_BYTES)
RUN_FOLDER_BYTES = 256 << 10
BAG_START_BYTES = 256 << 10


def default_config():
    """config/default.yaml of the source tree, else of the installed share directory."""
    here = Path(__file__).resolve().parents[3] / 'config' / 'default.yaml'
    if here.is_file():
        return str(here)
    try:
        from ament_index_python.packages import get_package_share_directory
        return os.path.join(get_package_share_directory('amb_ros'), 'config', 'default.yaml')
    except Exception:   # noqa: BLE001 - no ament index: report the source path
        return str(here)


def params_file(cfg, run_dir, lockstep):
    """The validated stack as a ROS params file (what --processes children read); keys
    ``/**/<node>`` so that it applies under any namespace."""
    from amb_ros.stack import stack_yaml
    path = Path(run_dir) / 'params.yaml'
    path.write_text(stack_yaml(cfg, '# validated by amb-run from the config; every value '
                               'explicit\n', sim_time=lockstep))
    return path


def check_outputs(dirs):
    """One line (ConfigError) for an output directory that cannot be made: it exists
    (also as a dangling symlink), a path component is a file, or the place is not
    writable. Checked before anything is created."""
    for what, d in dirs:
        if d is None:
            continue
        d = Path(d)
        if os.path.lexists(d):
            kind = 'a dangling symlink' if d.is_symlink() and not d.exists() else \
                'a file' if not d.is_dir() else 'a directory'
            if what != '--out' or not d.is_dir():
                raise ConfigError('%s %s already exists (%s)%s' % (
                    what, d, kind, '; a bag is never overwritten' if what == '--record'
                    else ''))
            continue
        up = existing_ancestor(d)
        if not up.is_dir():
            raise ConfigError('%s %s: %s is not a directory' % (what, d, up))
        try:
            ro = os.statvfs(up).f_flag & os.ST_RDONLY
        except OSError:
            ro = False
        if ro or not os.access(up, os.W_OK | os.X_OK):
            raise ConfigError('%s %s: %s is not writable' % (what, d, up))


def existing_ancestor(d):
    """The nearest folder above ``d`` that exists (where ``d`` would be made)."""
    up = Path(d).parent
    while not os.path.lexists(up) and up != up.parent:
        up = up.parent
    return up


def free_bytes(d):
    """Free bytes on the filesystem of ``d`` (or of its nearest existing ancestor), None
    when that cannot be read."""
    up = Path(d) if os.path.isdir(d) else existing_ancestor(d)
    try:
        vfs = os.statvfs(up)
    except OSError:
        return None
    return vfs.f_bavail * vfs.f_frsize


def check_space(needs):
    """One line (ConfigError) when a filesystem has less free space than what the run
    writes on it before its first step: ``needs`` [(what, path, bytes, why)] summed per
    filesystem. A disk that fills later is the recorder's named fault (``run.cli``
    warns before the start when the bag expected will not fit)."""
    per_fs = {}
    for what, d, n, why in needs:
        if d is None:
            continue
        up = Path(d) if os.path.isdir(d) else existing_ancestor(d)
        try:
            st, vfs = os.stat(up), os.statvfs(up)
        except OSError:
            continue                     # check_outputs has named what is wrong there
        fs = per_fs.setdefault(st.st_dev, {'at': up, 'free': vfs.f_bavail * vfs.f_frsize,
                                           'need': 0, 'what': []})
        fs['need'] += n
        fs['what'].append('%s %s: %s' % (what, d, why))
    for fs in per_fs.values():
        if fs['free'] < fs['need']:
            raise ConfigError('no room for the run on %s: %d bytes free, %d needed before the '
                              'first step (%s); free space there or give --out / --record '
                              'elsewhere' % (
                                  fs['at'], fs['free'], fs['need'], '; '.join(fs['what'])))


def make_dirs(created, *dirs):
    """mkdir each (parents too), remembering what was new so that a failure removes it."""
    for d in dirs:
        if d is None:
            continue
        d = Path(d)
        missing = []
        up = d
        while not up.exists():
            missing.append(up)
            up = up.parent
        d.mkdir(parents=True, exist_ok=True)
        created.extend(reversed(missing))


def remove_created(created):
    import shutil
    for d in reversed(created):
        shutil.rmtree(d, ignore_errors=True)


def jsonable(o):
    """NaN/inf -> None (JSON has no NaN), recursively."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    return o
