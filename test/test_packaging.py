"""The install layout colcon's ament_python build produces (setup.py build + install
--prefix, as colcon runs it): executables where `ros2 run` looks, config and
package.xml in share/, the ament index marker; an installed copy finds its config
through the ament index, not the source tree."""
import os
import subprocess
import sys

from amb_ros.executables import ROS_EXECUTABLES

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_colcon_style_install_layout(tmp_path):
    prefix, build = tmp_path / 'install', tmp_path / 'build'
    r = subprocess.run([sys.executable, 'setup.py', '-q', 'build', '--build-base', str(build),
                        'install', '--prefix', str(prefix), '--single-version-externally-managed',
                        '--record', str(tmp_path / 'record.txt')], cwd=ROOT, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    for name in ROS_EXECUTABLES:
        exe = prefix / 'lib' / 'amb_ros' / name
        assert exe.is_file() and os.access(exe, os.X_OK), name
    share = prefix / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'amb_ros').is_file()
    assert (share / 'amb_ros' / 'package.xml').is_file()
    for cfg in ('default.yaml', 'voronkov_1991.yaml', 'starikov_2023.yaml'):
        assert (share / 'amb_ros' / 'config' / cfg).is_file()
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ, PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(prefix))
    out = subprocess.run([sys.executable, '-c', 'import amb_ros.cli.run as r; print(r.__file__); '
                          'print(r.default_config())'], cwd=str(tmp_path), env=env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    mod, cfg = out.stdout.split()
    assert mod.startswith(str(site)) and cfg == str(share / 'amb_ros' / 'config' / 'default.yaml')
