"""ROS 2 bags as MCAP files that rosbag2 (Jazzy) and Foxglove open as they are.

- :class:`BagWriter` (``writer``): writes a bag with mcap's writer; never overwrites,
  flushes every ``FLUSH_PERIOD_S``, closes safely twice, survives a full disk.
- :class:`BagReader` (``reader``): topics and raw messages of a finished bag.
- ``loopbag.read_loop_bag``: a loop bag's topics decoded (rosbags) and as arrays.
- ``recover``: rebuilds a bag whose writer was killed (mcap's stream reader).
- ``schemas``: full ``ros2msg`` definitions; ``qos``: rosbag2's QoS YAML and adaptation
  rules; ``metadata``: the ``rosbag2`` metadata record; ``cdr``: JointStates serialized
  (by rosbags); ``bagfile``: the file itself (exclusive creation, room kept for a full disk).
- ``results.write_result_mcap``: an offline solve as a bag; ``plot.plot_bag``: a PNG.

Nothing here imports rclpy at import time.
"""
from .bagfile import create_bag_file
from .errors import BagError, BagExistsError, BagFormatError, DiskFullError
from .metadata import Topic
from .qos import QosProfile
from .reader import BagMessage, BagReader
from .writer import BagWriter, WriterOptions

__all__ = ['BagError', 'BagExistsError', 'BagFormatError', 'DiskFullError', 'Topic',
           'QosProfile', 'BagMessage', 'BagReader', 'BagWriter', 'WriterOptions',
           'create_bag_file']
