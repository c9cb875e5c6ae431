"""The package layout for colcon and ros2 run: build a copy with colcon in a temporary
workspace, find each executable the way ``ros2 run`` does (the ament index gives the
package prefix, the executable is <prefix>/lib/ul_inverse/<name>) and start two of them."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ros2_tools import colcon_workspace

ROOT = Path(__file__).resolve().parents[1]
EXECUTABLES = ('ul-inverse', 'feedforward', 'plant', 'recorder', 'replay', 'goal')


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    ws = tmp_path_factory.mktemp('colcon_ws')
    colcon_workspace(ws)
    return ws


def installed_env(ws: Path) -> dict:
    prefix = ws / 'install' / 'ul_inverse'
    site = prefix / 'lib' / f'python{sys.version_info.major}.{sys.version_info.minor}' / \
        'site-packages'
    env = dict(os.environ, AMENT_PREFIX_PATH=str(prefix), PYTHONPATH=str(site))
    env.pop('UL_INVERSE_BAGS', None)
    return env


def ros2_run_path(ws: Path, executable: str) -> Path:
    """What ``ros2 run ul_inverse EXE`` runs: the ament index's prefix + lib/<pkg>/<exe>."""
    code = ('from ament_index_python.packages import get_package_prefix; '
            'print(get_package_prefix("ul_inverse"))')
    out = subprocess.run([sys.executable, '-c', code], env=installed_env(ws),
                         capture_output=True, text=True, check=True).stdout.strip()
    return Path(out) / 'lib' / 'ul_inverse' / executable


def test_colcon_installs_every_executable_where_ros2_run_looks(workspace):
    for exe in EXECUTABLES:
        path = ros2_run_path(workspace, exe)
        assert path.is_file() and os.access(path, os.X_OK), path
    share = workspace / 'install' / 'ul_inverse' / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'ul_inverse').is_file()
    assert (share / 'ul_inverse' / 'package.xml').is_file()
    assert (share / 'ul_inverse' / 'config' / 'gains' / 'overhead_crane.yaml').is_file()
    assert (share / 'ul_inverse' / 'launch' / 'loop.launch.xml').is_file()


def test_the_installed_feedforward_starts_and_explains_itself(workspace):
    proc = subprocess.run([str(ros2_run_path(workspace, 'feedforward')), '--help'],
                          env=installed_env(workspace), capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert 'usage: ul-inverse feedforward' in proc.stdout and 'horizon' in proc.stdout


def test_the_installed_command_line_runs_from_the_install_space(workspace):
    """Without the development venv's editable install in the way (python -S skips its
    .pth files; the venv's site-packages stay on the path for numpy, rclpy, ...), the
    installed copy is imported, finds its config in share/, and runs."""
    import sysconfig
    env = installed_env(workspace)
    env['PYTHONPATH'] += os.pathsep + sysconfig.get_paths()['purelib']
    where = subprocess.run([sys.executable, '-S', '-c', 'import ul_inverse, ul_inverse.paths '
                            'as p; print(ul_inverse.__file__); print(p.config_dir()); '
                            'from ul_inverse.ros.common import discovery_profile as d; '
                            'print(d())'],
                           env=env, cwd=workspace, capture_output=True, text=True,
                           check=True).stdout.split()
    assert all(w.startswith(str(workspace / 'install')) for w in where), where
    proc = subprocess.run([sys.executable, '-S', str(ros2_run_path(workspace, 'ul-inverse')),
                           'analyze', 'two_mass'], env=env, cwd=workspace,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert '"realization": "tangent"' in proc.stdout
