"""The code passes the linter (ruff, pyflakes and pycodestyle as ruff.toml selects):
unused imports and names, undefined names, lines over the house's length. ruff is a
pin of the suite's venv (requirements.txt); a colcon workspace without it skips."""
import os
import subprocess
import sys

import pytest

pytest.importorskip('ruff')
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _ruff(*paths, cwd=ROOT):
    return subprocess.run([sys.executable, '-m', 'ruff', 'check', '--no-cache',
                           '--config', os.path.join(ROOT, 'ruff.toml')] + list(paths),
                          cwd=cwd, capture_output=True, text=True, timeout=600)


def test_the_package_its_tests_and_benchmarks_pass_the_linter():
    r = _ruff('amb_ros', 'test', 'bench')
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_linter_finds_what_it_is_there_for(tmp_path):
    """The same configuration on a file with an unused import, an undefined name and
    a long line reports all three."""
    (tmp_path / 'bad.py').write_text('import os\n\nx = y\nz = "%s"\n' % ('a' * 100))
    r = _ruff('bad.py', cwd=tmp_path)
    assert r.returncode == 1
    for code in ('F401', 'F821', 'E501'):
        assert code in r.stdout, r.stdout
