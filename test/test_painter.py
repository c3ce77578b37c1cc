"""report.painter: the run's figures drawn by the painter (on two cores, forked after
its import) are the figures this process draws (the same bytes), and none is lost
when the painter is gone or a job fails."""
import os

import numpy as np
import pytest

from amb_ros.report import plots
from amb_ros.report.painter import Painters, default_workers, split

pytestmark = pytest.mark.core


def run_jobs(d, contact=False):
    """The jobs of a short made-up run: a rotor lifting to its setpoint and circling."""
    n = 3000
    t = np.arange(n) * 1e-4
    ramp = np.minimum(t / 0.1, 1.0)[:, None]
    sp = np.array([0.0, 1e-4, 1e-4, 1e-4, 1e-4])
    X = -2e-4 * (1 - ramp) + sp * ramp + 5e-6 * np.sin(2 * np.pi * 50 * t)[:, None]
    names = ['z', 'xa', 'ya', 'xb', 'yb']
    cnames = ['c%d' % j for j in range(10)]
    rng = np.random.default_rng(1)
    I = 1.0 + 0.1 * rng.standard_normal((n, 10))
    V = rng.standard_normal((n, 10))
    return plots.jobs(d, t, names, X, sp, cnames, I, t, V[:, :2], V[:, 2:], 2.5e-4, False,
                      whirl=contact)


def test_the_painter_draws_the_same_files_as_this_process(tmp_path):
    here = plots.draw(run_jobs(tmp_path / 'here', contact=True))
    with Painters(2) as p:
        there = p.paint(run_jobs(tmp_path / 'there', contact=True))
    assert [os.path.basename(f) for f in here] == [os.path.basename(f) for f in there] == [
        'positions.png', 'currents.png', 'voltages.png', 'orbit.png', 'whirl.png']
    for a, b in zip(here, there):
        assert open(a, 'rb').read() == open(b, 'rb').read(), b


def test_a_dead_painter_s_figures_are_drawn_here_and_closing_ends_it(tmp_path):
    p = Painters(2)
    proc = p.proc
    try:
        proc.kill()
        proc.wait()
        files = p.paint(run_jobs(tmp_path))
    finally:
        p.close()
    assert len(files) == 4 and all(os.path.getsize(f) > 1000 for f in files)
    with Painters(2) as q:
        alive = q.proc
        assert len(q.paint(run_jobs(tmp_path / 'q'))) == 4
    assert alive.returncode is not None and q.proc is None


def test_a_job_that_fails_in_the_painter_fails_here_as_it_would_alone(tmp_path):
    bad = [('positions', (str(tmp_path), (np.arange(3.0), np.zeros((4, 1)), None), ['z'],
                          False))]            # 3 times, 4 samples: matplotlib refuses
    with pytest.raises(ValueError):
        plots.draw(bad)
    with Painters(1) as p:
        with pytest.raises(ValueError):
            p.paint(bad)
        assert p.proc.poll() is None                       # the painter lives on
        assert len(p.paint(run_jobs(tmp_path))) == 4


def test_the_dearest_figures_are_shared_out_first():
    todo = [(name, ()) for name in ('positions', 'channels', 'channels', 'orbits')]
    assert split(todo, 2) == [[3], [1, 2, 0]]             # 5 against 2 + 2 + 1
    assert split(todo, 1) == [[3, 1, 2, 0]]
    assert split(todo[:1], 2) == [[0]]


def test_two_cores_where_there_are_two(monkeypatch):
    monkeypatch.setattr(os, 'cpu_count', lambda: 8)
    assert default_workers() == 2
    monkeypatch.setattr(os, 'cpu_count', lambda: 1)
    assert default_workers() == 1


def test_what_the_painter_is_handed_does_not_grow_with_the_run(tmp_path):
    """The jobs carry what the figures draw (each pixel column's extremes, each distinct
    orbit segment), not the run: ten times the samples, about the same bytes."""
    import pickle

    def size(n):
        t = np.arange(n) * 1e-4
        X = 1e-4 + 5e-6 * np.sin(2 * np.pi * 50 * t)[:, None] * np.ones((1, 5))
        X[:, 2] = 1e-4 + 5e-6 * np.cos(2 * np.pi * 50 * t)
        X[:, 4] = X[:, 2]
        I = 1.0 + X * 1e3
        I = np.hstack([I, I])
        todo = plots.jobs(tmp_path, t, ['z', 'xa', 'ya', 'xb', 'yb'], X, np.full(5, 1e-4),
                          ['c%d' % j for j in range(10)], I, t, I[:, :2], I[:, 2:], 2.5e-4,
                          False)
        return len(pickle.dumps(todo)), X.nbytes + 2 * I.nbytes
    small, _ = size(20_000)
    large, raw = size(200_000)
    assert large < 1.2 * small and large < 0.05 * raw, (small, large, raw)
    files = plots.draw(plots.jobs(tmp_path, np.arange(10) * 1e-4, list('zabcd'),
                                  np.zeros((10, 5)), np.zeros(5), ['c%d' % j for j in range(10)],
                                  np.ones((10, 10)), np.arange(10) * 1e-4, np.ones((10, 2)),
                                  np.ones((10, 8)), 2.5e-4, False))
    assert len(files) == 4                     # a run shorter than the pixels: drawn whole
