"""amb-run --sweep: a study file checked key by key, its cases seeded, one row per case,
the same rows again with the same seed."""
import csv
import os
import subprocess
import sys

import pytest

from amb_ros.config import ConfigError
from amb_ros.cli.run.sweep import cases, load_sweep
from amb_ros.stack import load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, '..', 'config')


def test_the_shipped_studies_build_their_cases():
    cfg = load_stack(os.path.join(CONFIG, 'default.yaml'))
    tol = cases(load_sweep(os.path.join(CONFIG, 'sweeps', 'tolerance.yaml')), cfg, 'tol')
    assert len(tol) == 32 and len({c[0] for c in tol}) == 32
    # the plant's truth moves, the controllers keep the config's model
    k = [c[1]['plant']['radial_bearing.k'] for c in tol]
    assert len(set(k)) == 32 and all(c[1]['radial_controller']['radial_bearing.k'] ==
                                     cfg['radial_controller']['radial_bearing.k'] for c in tol)
    grid = cases(load_sweep(os.path.join(CONFIG, 'sweeps', 'gain_grid.yaml')), cfg, 'grid')
    assert len(grid) == 25
    assert {c[2]['radial_controller/cascade.Kp'] for c in grid} == {3.5e5, 5e5, 7.0258e5,
                                                                    1e6, 1.4e6}


@pytest.mark.parametrize('text, key', [
    ('draws: 3\nshape: 2\n', 'unknown keys'),
    ('random:\n  plant/no_such.thing: {normal: 0.1}\n', 'plant/no_such.thing'),
    ('random:\n  plant/rotor.mass: {normal: 3}\n', 'random.plant/rotor.mass'),
    ('random:\n  plant/rotor.mass: {uniform: [2, 1]}\n', 'random.plant/rotor.mass'),
    ('grid:\n  radial_controller/cascade.Kp: 5\n', 'grid.radial_controller/cascade.Kp'),
    ('draws: 0\nrandom:\n  plant/rotor.mass: {normal: 0.1}\n', 'draws = 0'),
    ('seed: 1\n', 'nothing varies')])
def test_a_bad_study_is_one_line_naming_the_key(tmp_path, text, key):
    f = tmp_path / 's.yaml'
    f.write_text(text)
    with pytest.raises(ConfigError) as e:
        load_sweep(str(f))
    assert key in str(e.value) and 'allowed' in str(e.value) or 'nothing' in str(e.value)


def test_a_value_out_of_its_range_is_refused_before_any_case_runs(tmp_path):
    f = tmp_path / 's.yaml'
    f.write_text('grid:\n  plant/rotor.mass: [36.0, -1.0]\n')
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--sweep', str(f), '--out',
                        str(tmp_path / 'o')], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and 'rotor.mass' in lines[0] and 'allowed' in lines[0], lines
    assert not any((tmp_path / 'o').glob('*'))


def _study(path, out, *extra, jobs=2):
    """The rows of ``amb-run --sweep path --jobs N`` (sweep.csv), its files checked."""
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--sweep', str(path), '--jobs',
                        str(jobs), '--out', str(out)] + list(extra), capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    rows = [ln for ln in r.stdout.splitlines() if ln.startswith('[')]
    assert rows and all('rows/s, ' in ln for ln in rows), rows[:3]   # progress as rows come
    assert 'rows/s, done in' in rows[-1]
    (d,) = out.iterdir()
    assert (d / 'sweep.png').is_file() and (d / 'sweep.json').is_file()
    assert not any(d.glob('case_*/bag'))                 # the bags are not kept
    with open(d / 'sweep.csv') as fh:
        return list(csv.DictReader(fh))


def test_a_seeded_study_gives_one_row_per_draw_and_the_same_rows_again(tmp_path):
    """The shipped Monte Carlo study on two workers: one row per draw, every draw
    levitates; the same study cut to 8 draws (in the file, or by --draws), on one
    worker, gives the same rows twice (its seed), the first 8 draws of the 32."""
    f = os.path.join(CONFIG, 'sweeps', 'tolerance.yaml')
    a = _study(f, tmp_path / 'a')
    assert [row['case'] for row in a] == ['case_%04d' % i for i in range(32)]
    assert len({row['plant/rotor.mass'] for row in a}) == 32
    assert all(row['levitated'] == 'True' for row in a)
    assert all(row['iso_14839_3'] in 'ABCD' for row in a)
    short = tmp_path / 'short.yaml'
    with open(f) as fh:
        text = fh.read()
    assert 'draws: 32' in text
    short.write_text(text.replace('draws: 32', 'draws: 8'))
    b, c = _study(short, tmp_path / 'b', jobs=1), _study(f, tmp_path / 'c', '--draws', '8',
                                                         jobs=1)
    assert len(b) == 8 and b == c
    assert len({row['plant/rotor.mass'] for row in b}) == 8
    keys = [k for k in a[0] if '/' in k]                # the drawn parameters
    assert [[r[k] for k in keys] for r in b] == [[r[k] for k in keys] for r in a[:8]]


@pytest.mark.parametrize('args, words', [
    (['--draws', '8'], '--draws sets the draws of a study: give --sweep FILE too'),
    (['--sweep', 'config/sweeps/tolerance.yaml', '--draws', '0'],
     '--draws = 0 is out of range: allowed 1..100000')])
def test_draws_on_the_command_line_are_checked(tmp_path, args, words):
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--out', str(tmp_path / 'o')] +
                       args, capture_output=True, text=True, timeout=120,
                       cwd=os.path.dirname(CONFIG))
    assert r.returncode == 2 and words in r.stderr and 'Traceback' not in r.stderr, r.stderr
    assert not (tmp_path / 'o').exists()


def test_a_study_s_progress_is_its_rate_and_what_is_left(monkeypatch):
    """RowRate: rows per wall second since the start, the rest at that rate."""
    from amb_ros.cli.run import study
    now = [100.0]
    monkeypatch.setattr(study.time, 'monotonic', lambda: now[0])
    rate = study.RowRate(10)
    now[0] = 104.0
    assert rate.tick() == '0.25 rows/s, ETA 36 s'          # 1 row in 4 s: 9 left
    now[0] = 108.0
    for _ in range(9):
        text = rate.tick()
    assert text == '1.2 rows/s, done in 8 s'
