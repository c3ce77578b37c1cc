"""./amb's bootstrap: clear one-line errors for a bad environment, nothing half-built."""
import os
import shutil
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def copy_project(tmp_path):
    """The files the bootstrap reads, in a scratch project (so .venv/ here is untouched)."""
    dst = tmp_path / 'proj'
    (dst / 'amb_ros').mkdir(parents=True)
    (dst / 'resource').mkdir()
    for rel in ('amb', 'requirements.txt', 'setup.py', 'setup.cfg', 'package.xml',
                'amb_ros/executables.py', 'amb_ros/entry.py', 'amb_ros/__init__.py',
                'resource/amb_ros'):
        shutil.copy(os.path.join(ROOT, rel), dst / rel)
    (dst / 'config').mkdir()
    return dst


def base_env(path):
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(('ROS_', 'AMENT_', 'PYENV', 'VIRTUAL_ENV', 'PIP_'))}
    env.update(PATH=path, HOME='/nonexistent')
    return env


def test_no_python312_is_one_clear_line(tmp_path):
    proj = copy_project(tmp_path)
    empty = tmp_path / 'bin'          # PATH with no python3.12 and no pyenv
    empty.mkdir()
    r = subprocess.run([sys.executable, str(proj / 'amb'), 'test'], capture_output=True,
                       text=True, env=base_env(str(empty)), timeout=120)
    assert r.returncode == 1
    assert len(r.stderr.strip().splitlines()) == 1
    assert 'no Python 3.12 found' in r.stderr and 'Traceback' not in r.stderr
    assert not (proj / '.venv').exists()


def test_unreachable_index_leaves_no_half_built_venv(tmp_path):
    proj = copy_project(tmp_path)
    py312 = os.path.realpath(sys.executable)          # the venv's own 3.12
    bindir = tmp_path / 'bin'
    bindir.mkdir()
    os.symlink(py312, bindir / 'python3.12')
    env = base_env(str(bindir) + ':/usr/bin:/bin')
    env.update(PIP_INDEX_URL='http://127.0.0.1:9/simple', PIP_EXTRA_INDEX_URL='',
               PIP_FIND_LINKS='', PIP_NO_CACHE_DIR='1', PIP_RETRIES='0', PIP_TIMEOUT='2',
               PIP_CONFIG_FILE=os.devnull)
    r = subprocess.run([sys.executable, str(proj / 'amb'), 'test'], capture_output=True,
                       text=True, env=env, timeout=300)
    assert r.returncode == 1
    last = r.stderr.strip().splitlines()[-1]
    assert 'pip install of the pinned packages failed' in last
    assert 'package index reachable' in last
    assert 'Traceback' not in r.stderr
    assert not (proj / '.venv').exists()      # removed, so the next run rebuilds it


def load_amb(proj):
    import importlib.machinery
    import importlib.util
    loader = importlib.machinery.SourceFileLoader('amb_script', str(proj / 'amb'))
    spec = importlib.util.spec_from_loader('amb_script', loader)
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    return mod


def sound_python(venv):
    """bin/python of a scratch venv: this test venv's interpreter, with its packages."""
    py = venv / 'bin' / 'python'
    py.write_text('#!/bin/sh\nexec %s "$@"\n' % sys.executable)
    py.chmod(0o755)


def test_broken_or_outdated_venv_is_detected_for_rebuild(tmp_path):
    proj = copy_project(tmp_path)
    amb = load_amb(proj)
    venv = proj / '.venv'
    (venv / 'bin').mkdir(parents=True)
    assert amb.venv_problem(False) == 'its python is missing'
    sound_python(venv)
    assert amb.venv_problem(False) == 'it was never completed'   # no stamp
    (venv / amb.STAMP_NAME).write_text(amb.wanted_stamp(False) + '\n')
    assert amb.venv_healthy(False)                           # complete
    assert not amb.venv_healthy(True)                        # built for another ROS source
    with open(proj / 'requirements.txt', 'a') as f:          # a changed pin list
        f.write('# changed\n')
    assert 'requirements.txt' in amb.venv_problem(False)
    (venv / amb.STAMP_NAME).write_text(amb.wanted_stamp(False) + '\n')
    (venv / 'bin' / 'python').unlink()                       # base Python gone: dangling
    os.symlink(str(tmp_path / 'gone' / 'python3.12'), venv / 'bin' / 'python')
    assert not amb.venv_healthy(False)


def test_a_damaged_venv_is_noticed_and_rebuilt(tmp_path):
    """A venv whose files are in place but whose rclpy no longer imports (a deleted
    module, a truncated .so) fails the import check, and ./amb rebuilds it."""
    proj = copy_project(tmp_path)
    amb = load_amb(proj)
    venv = proj / '.venv'
    (venv / 'bin').mkdir(parents=True)
    (venv / amb.STAMP_NAME).write_text(amb.wanted_stamp(False) + '\n')
    sound_python(venv)
    assert amb.venv_healthy(False)                           # a sound venv passes
    broken = tmp_path / 'broken' / 'rclpy'
    broken.mkdir(parents=True)
    (broken / '__init__.py').write_text('raise ImportError("librclpy.so: file too short")\n')
    (venv / 'bin' / 'python').unlink()
    wrapper = venv / 'bin' / 'python'
    wrapper.write_text('#!/bin/sh\nPYTHONPATH=%s exec %s "$@"\n' % (broken.parent, sys.executable))
    wrapper.chmod(0o755)
    assert not amb.venv_healthy(False)
    assert 'librclpy.so: file too short' in amb.venv_problem(False)
    rebuilt, said = [], []
    amb.build_venv = lambda: rebuilt.append(True)
    amb.say = said.append
    amb.ensure_venv()
    assert rebuilt == [True]
    # the user is told why, in one line
    assert said == ['.venv is outdated or broken (its check failed: ImportError: librclpy.so: '
                    'file too short): rebuilding it'], said


def test_a_file_missing_or_truncated_against_pips_record_is_noticed(tmp_path):
    """rclpy/node.py deleted or a .so truncated: the files no longer match the RECORD pip
    wrote, whether or not the module is imported by the check itself."""
    proj = copy_project(tmp_path)
    amb = load_amb(proj)
    venv = proj / '.venv'
    (venv / 'bin').mkdir(parents=True)
    (venv / amb.STAMP_NAME).write_text(amb.wanted_stamp(False) + '\n')
    site = tmp_path / 'site'
    pkg, info = site / 'fakepkg', site / 'fakepkg-1.0.dist-info'
    pkg.mkdir(parents=True)
    info.mkdir()
    (pkg / 'node.py').write_text('X = 1\n')
    (pkg / 'lib.so').write_bytes(b'\0' * 64)
    (info / 'METADATA').write_text('Metadata-Version: 2.1\nName: fakepkg\nVersion: 1.0\n')
    (info / 'RECORD').write_text('fakepkg/node.py,,6\nfakepkg/lib.so,,64\n'
                                 'fakepkg-1.0.dist-info/RECORD,,\n')
    py = venv / 'bin' / 'python'
    py.write_text('#!/bin/sh\nPYTHONPATH=%s exec %s "$@"\n' % (site, sys.executable))
    py.chmod(0o755)
    assert amb.venv_healthy(False)                           # every file as recorded
    (pkg / 'lib.so').write_bytes(b'\0' * 10)                 # truncated
    assert not amb.venv_healthy(False)
    assert 'damaged: ' in amb.venv_problem(False) and 'lib.so (fakepkg)' in \
        amb.venv_problem(False)
    (pkg / 'lib.so').write_bytes(b'\0' * 64)
    assert amb.venv_healthy(False)
    (pkg / 'node.py').unlink()                               # deleted
    assert not amb.venv_healthy(False)


def test_the_venvs_own_python_first_on_path_is_never_the_builder(tmp_path, monkeypatch):
    """After `eval "$(./amb env)"` .venv/bin is first on PATH: the interpreter that builds
    the new venv is the one its python3.12 links to, outside the venv it deletes."""
    proj = copy_project(tmp_path)
    amb = load_amb(proj)
    real = os.path.realpath(sys.executable)
    vbin = proj / '.venv' / 'bin'
    vbin.mkdir(parents=True)
    os.symlink(real, vbin / 'python3.12')
    monkeypatch.setenv('PATH', '%s:/usr/bin:/bin' % vbin)
    monkeypatch.delenv('ROS_DISTRO', raising=False)
    exe, system_ros = amb.find_python312()
    assert exe == real and not system_ros
    assert not exe.startswith(str(proj / '.venv'))
    # a venv that holds a copy, not a link, is passed over altogether
    (vbin / 'python3.12').unlink()
    shutil.copy(real, vbin / 'python3.12')
    monkeypatch.setenv('PATH', str(vbin))
    monkeypatch.setattr(amb.shutil, 'which', lambda name: str(vbin / name)
                        if name == 'python3.12' else None)
    with pytest.raises(amb.BootstrapError):
        amb.find_python312()
