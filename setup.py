"""ament_python package ul_inverse: inverse dynamics of underactuated systems in partly
specified motion (Blajer & Kolodziejczyk 2008), offline and as ROS 2 nodes.

Everything is declared in setup.cfg, so that colcon identifies the package from setup.cfg
alone (colcon-core's python identification needs a bare ``setup()``), and colcon-ros
(ament_python, via package.xml) builds it the same way."""
from setuptools import setup

setup()
