"""What every node process shares: the environment, start-up and shutdown, a spin loop.

A node module's ``main(argv)`` parses its own options first (so ``--help`` needs no DDS),
then either::

    return node_main('name', MyNode, SETTINGS, argv, description=...)

or, when it needs its own loop::

    with ros_session(ros_args) as stop:
        node = MyNode(options)
        try:
            spin([node], stop, until=lambda: node.done)
        finally:
            node.destroy_node()

Why not ``rclpy.spin``: the EventsExecutor spins at 100 % CPU when idle and ignores
signals, and ``SingleThreadedExecutor.spin()`` often hangs on SIGTERM. Here rclpy's own
signal handlers are off; SIGINT and SIGTERM set a flag (:class:`StopFlag`) that the loop
polls every ``SPIN_PERIOD_S``.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
from contextlib import contextmanager
from typing import Any, Callable, Iterable, Iterator, MutableMapping, Sequence

# default discovery: this machine only, unless the user chose otherwise
DEFAULT_DISCOVERY_RANGE = 'LOCALHOST'
# how long one spin_once may block: bounds the reaction time to a signal [s]
SPIN_PERIOD_S = 0.1
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
# Fast DDS's XML profiles: the file ul_inverse sets, and the variables a user may have set
DISCOVERY_PROFILE = 'fastdds_discovery.xml'
PROFILES_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def prepare_environment(environ: MutableMapping[str, str] | None = None) -> None:
    """Defaults for the middleware, each unless the user set it:

    - ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (a user who set the older
      ``ROS_LOCALHOST_ONLY`` keeps that choice too);
    - ``FASTRTPS_DEFAULT_PROFILES_FILE=<config>/fastdds_discovery.xml`` (quicker
      announcements: with Fast DDS's defaults a publisher that joins a running topic was
      matched only after seconds), unless a profiles file is set already.

    Must run before ``rclpy.init`` (the middleware reads the variables when it starts).
    """
    env = os.environ if environ is None else environ
    if 'ROS_AUTOMATIC_DISCOVERY_RANGE' not in env and 'ROS_LOCALHOST_ONLY' not in env:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = DEFAULT_DISCOVERY_RANGE
    if not any(env.get(k) for k in PROFILES_VARIABLES):
        profile = discovery_profile()
        if profile is not None:
            env[PROFILES_VARIABLES[0]] = str(profile)


def discovery_profile():
    """config/fastdds_discovery.xml (source tree or share/ul_inverse/config), or None."""
    from ..paths import config_dir
    path = config_dir() / DISCOVERY_PROFILE
    return path if path.is_file() else None


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """``(own arguments, ROS arguments)``: the ROS ones are each ``--ros-args ... [--]``
    block, returned with their ``--ros-args`` markers, ready for ``rclpy.init``."""
    own: list[str] = []
    ros: list[str] = []
    inside = False
    for arg in argv:
        if arg == '--ros-args':
            inside = True
            ros.append(arg)
        elif inside and arg == '--':
            inside = False
        elif inside:
            ros.append(arg)
        else:
            own.append(arg)
    return own, ros


class StopFlag:
    """Set by SIGINT/SIGTERM once :meth:`install` ran, or by :meth:`request`."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.signal: int | None = None
        self._previous: dict[int, Any] = {}

    @property
    def requested(self) -> bool:
        return self._event.is_set()

    def request(self, signum: int | None = None) -> None:
        if signum is not None and self.signal is None:
            self.signal = signum
        self._event.set()

    def wait(self, timeout: float) -> bool:
        """Sleep up to ``timeout`` seconds or until a stop is requested; True if it was."""
        return self._event.wait(timeout)

    def install(self) -> None:
        """Catch SIGINT and SIGTERM (main thread only; elsewhere this does nothing)."""
        if threading.current_thread() is not threading.main_thread():
            return
        for signum in STOP_SIGNALS:
            self._previous[signum] = signal.signal(signum, self._handle)

    def restore(self) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()

    def _handle(self, signum: int, frame: object) -> None:
        self.request(signum)


@contextmanager
def ros_session(ros_args: Sequence[str] = (), *, handle_signals: bool = True,
                program: str = 'ul-inverse', stop: StopFlag | None = None
                ) -> Iterator[StopFlag]:
    """``rclpy.init`` (without rclpy's signal handlers) ... ``rclpy.shutdown``.

    Yields the :class:`StopFlag` that SIGINT/SIGTERM set while the session lasts; pass
    ``stop`` (already installed) to catch signals from before the session, e.g. while
    rclpy is imported.
    """
    prepare_environment()
    own = stop is None
    flag = StopFlag() if own else stop
    if own and handle_signals:
        flag.install()
    try:
        import rclpy
        from rclpy.signals import SignalHandlerOptions
        rclpy.init(args=[program, *ros_args], signal_handler_options=SignalHandlerOptions.NO)
        yield flag
    finally:
        if 'rclpy' in sys.modules:
            sys.modules['rclpy'].try_shutdown()
        if own:
            flag.restore()


def make_executor(nodes: Iterable[Any]):
    """A SingleThreadedExecutor holding ``nodes``."""
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor()
    for node in nodes:
        executor.add_node(node)
    return executor


def spin(nodes_or_executor: Any, stop: StopFlag, *,
         until: Callable[[], bool] | None = None,
         on_tick: Callable[[], None] | None = None,
         period: float = SPIN_PERIOD_S) -> str:
    """Spin until a stop is requested, ``until()`` is true, or the context shuts down.

    ``nodes_or_executor``: an executor, or an iterable of nodes (a SingleThreadedExecutor
    is made for them). ``on_tick`` runs after every ``spin_once``. Returns why it ended:
    ``'signal'``, ``'done'`` or ``'shutdown'``.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    executor = (nodes_or_executor if hasattr(nodes_or_executor, 'spin_once')
                else make_executor(nodes_or_executor))
    try:
        while rclpy.ok(context=executor.context):
            if stop.requested:
                return 'signal'
            if until is not None and until():
                return 'done'
            executor.spin_once(timeout_sec=period)
            if on_tick is not None:
                on_tick()
    except ExternalShutdownException:
        pass
    return 'signal' if stop.requested else 'shutdown'


def node_main(name: str, node_class: Callable[..., Any], table: Sequence[Any],
              argv: Sequence[str] | None, *, description: str,
              extra_usage: Sequence[tuple[str, str]] = (),
              managed_class: Callable[..., Any] | None = None) -> int:
    """The ``main`` of a node that takes an optional SYSTEM argument: parse it (``--help``
    lists the node's settings, no DDS needed), start the node under ``rclpy.init``, spin it
    until SIGINT/SIGTERM (or until its ``done``), destroy it and shut down. With
    ``managed_class``, ``--managed`` starts that (lifecycle) class instead. A node that
    cannot start (a bad parameter) says so in one line: exit status 2; one that ends
    ``failed``: 1."""
    import argparse
    from ..loop.settings import usage
    argv = list(sys.argv[1:] if argv is None else argv)
    own, ros_args = split_ros_args(argv)
    parser = argparse.ArgumentParser(prog=f'ul-inverse {name}', description=description,
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog=usage(table, extra_usage))
    parser.add_argument('system', nargs='?', help='shortcut for -p system:=SYSTEM')
    if managed_class is not None:
        parser.add_argument('--managed', action='store_true',
                            help='a managed (lifecycle) node: unconfigured until '
                                 '`ros2 lifecycle set` (or a launch file) configures and '
                                 'activates it')
    args = parser.parse_args(own)
    if getattr(args, 'managed', False):
        node_class = managed_class
    other = [a.split(':=', 1)[1] for b, a in zip(ros_args, ros_args[1:])
             if b in ('-p', '--param') and a.startswith('system:=')]
    if args.system is not None and any(v != args.system for v in other):
        print(f'{name}: the system is given twice: {args.system} (the argument) and '
              f'{other[-1]} (-p system:=); give one', file=sys.stderr)
        return 2
    with ros_session(ros_args, program=name) as stop:
        try:
            node = node_class(args.system)
        except Exception as exc:        # a bad parameter: one line, no traceback
            print(f'{name}: {exc}', file=sys.stderr)
            return 2
        node.stop = stop    # for loops inside a callback (the plant's catch-up)
        try:
            spin([node], stop, until=lambda: getattr(node, 'done', False))
        finally:
            node.destroy_node()
    return 1 if getattr(node, 'failed', False) else 0
