"""Where the shipped files are: config/ in the source tree, or share/ul_inverse/config."""
from __future__ import annotations

import os
import sys
from pathlib import Path


def config_dir() -> Path:
    """The folder of the shipped parameter files and example trajectories."""
    here = Path(__file__).resolve().parent
    candidates = [here.parent / 'config']
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory('ul_inverse')) / 'config')
    except Exception:   # no ament index (plain pip install): fall through
        pass
    candidates.append(Path(sys.prefix) / 'share' / 'ul_inverse' / 'config')
    for c in candidates:
        if c.is_dir():
            return c
    return candidates[0]


def example_name(model) -> str:
    """The name under which a model's shipped files and gains live (elastic_arm_1link for
    links=1)."""
    links = model.structural.get('links') if model.structural else None
    return f'{model.name}_1link' if links == 1 else model.name


def example_trajectory(system: str) -> Path | None:
    path = config_dir() / f'{system}_example.csv'
    return path if path.exists() else None


def bags_dir() -> Path:
    return Path(os.environ.get('UL_INVERSE_BAGS', 'bags'))
