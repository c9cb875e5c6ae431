"""ul_inverse.loop.drawing and ul_inverse.ros.markers: the machines are drawn where their models
put them, and every marker array is complete, with stable ids and no stale markers."""
from __future__ import annotations

import copy
import functools
import math

import numpy as np
import pytest

from ul_inverse.loop import drawing as viz
from ul_inverse.loop.drawing import parts as viz_parts, sketches as viz_sketches
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem

TOL = 1e-9
VARIANTS = (('two_mass', None), ('elastic_arm', 1), ('elastic_arm', 2),
            ('overhead_crane', None), ('rotary_crane', None), ('ship', None),
            ('aircraft', None))


@functools.lru_cache(maxsize=None)
def problem(system, links=None, params=()):
    return Problem(get_model(system, {'links': links} if links else {}), dict(params))


def random_q(system, rng):
    """A coordinate vector of the system in a plausible range."""
    n = problem(system, 2 if system == 'elastic_arm' else None).model.n
    q = rng.uniform(-0.6, 0.6, size=n)
    if system == 'overhead_crane':
        q[:3] = rng.uniform([-2, -2, 1], [4, 3, 6])
    if system == 'rotary_crane':
        q[0], q[1], q[2] = rng.uniform(-3, 3), rng.uniform(1, 6), rng.uniform(1, 6)
    if system == 'ship':
        q[:3] = rng.uniform([-500, -500, -math.pi], [500, 500, math.pi])
    if system == 'aircraft':
        q[:3] = rng.uniform([-1e3, -1e3, -2e3], [1e3, 1e3, -100])
    return q


def parts_of(machine, q, desired_path=None):
    return {p.name: p for p in machine.parts(q, desired_path)}


def q_for(system, links, rng):
    q = random_q(system, rng)
    return q[:problem(system, links).model.n]


# --- where the model says ------------------------------------------------------------------

@pytest.mark.parametrize('seed', range(5))
def test_overhead_crane_payload_is_at_phi_and_the_rope_runs_from_the_trolley(seed):
    pr = problem('overhead_crane')
    q = random_q('overhead_crane', np.random.default_rng(seed))
    parts = parts_of(viz.Machine(pr.model, pr.params), q)
    payload, rope, trolley = parts['payload'], parts['rope'], parts['trolley']
    np.testing.assert_allclose(payload.center, pr.Phi(q), rtol=0, atol=TOL)
    suspension = np.array([q[0], q[1], 0.0])
    np.testing.assert_allclose(rope.points, [suspension, pr.Phi(q)], rtol=0, atol=TOL)
    bottom = trolley.center - trolley.rotation[:, 2] * trolley.size[2] / 2
    np.testing.assert_allclose(bottom, suspension, rtol=0, atol=TOL)
    assert parts['girder'].center[0] == pytest.approx(q[0], abs=TOL)


@pytest.mark.parametrize('seed', range(5))
def test_rotary_crane_payload_is_at_phi_and_the_rope_runs_from_the_trolley_on_the_jib(seed):
    pr = problem('rotary_crane')
    q = random_q('rotary_crane', np.random.default_rng(seed))
    parts = parts_of(viz.Machine(pr.model, pr.params), q)
    np.testing.assert_allclose(parts['payload'].center, pr.Phi(q), rtol=0, atol=TOL)
    suspension = q[1] * np.array([math.cos(q[0]), math.sin(q[0]), 0.0])
    np.testing.assert_allclose(parts['rope'].points, [suspension, pr.Phi(q)], rtol=0, atol=TOL)
    trolley, jib = parts['trolley'], parts['jib']
    bottom = trolley.center - trolley.rotation[:, 2] * trolley.size[2] / 2
    np.testing.assert_allclose(bottom, suspension, rtol=0, atol=TOL)
    np.testing.assert_allclose(jib.rotation[:, 0], suspension / q[1], rtol=0, atol=TOL)


@pytest.mark.parametrize('seed', range(5))
def test_two_link_arm_links_end_where_the_link_angles_put_them(seed):
    pr = problem('elastic_arm', 2)
    q = random_q('elastic_arm', np.random.default_rng(seed))
    parts = parts_of(viz.Machine(pr.model, pr.params), q)
    l1, l2 = pr.params['l']
    q1, q2 = pr.Phi(q)          # the outputs are the link angles
    elbow = np.array([l1 * math.cos(q1), 0.0, l1 * math.sin(q1)])
    tip = elbow + np.array([l2 * math.cos(q1 + q2), 0.0, l2 * math.sin(q1 + q2)])
    np.testing.assert_allclose(parts['link_1'].points, [np.zeros(3), elbow], rtol=0, atol=TOL)
    np.testing.assert_allclose(parts['link_2'].points, [elbow, tip], rtol=0, atol=TOL)
    np.testing.assert_allclose(parts['tip'].center, tip, rtol=0, atol=TOL)
    for i, joint in enumerate((np.zeros(3), elbow)):
        motor = parts[f'motor_{i + 1}']
        np.testing.assert_allclose(motor.center, joint, rtol=0, atol=TOL)
        np.testing.assert_allclose(abs(motor.rotation[1, 2]), 1.0, atol=TOL)  # axis normal
        # to the arm's plane


def test_two_link_arm_rotor_pointers_show_the_motor_angles():
    pr = problem('elastic_arm', 2)
    q = np.array([0.3, -0.4, 0.5, 0.2])          # q1, q2, theta1, theta2
    parts = parts_of(viz.Machine(pr.model, pr.params), q)
    for name, angle in (('rotor_1', 0.5), ('rotor_2', 0.3 + 0.2)):
        a, b = parts[name].points
        assert math.atan2(b[2] - a[2], b[0] - a[0]) == pytest.approx(angle, abs=TOL)


def test_single_link_arm_hangs_down_at_zero_and_turns_with_q1():
    pr = problem('elastic_arm', 1)
    machine = viz.Machine(pr.model, pr.params)
    L = viz_sketches.one_link_length(pr.params)
    assert L == pytest.approx(3 * 1.0 * 9.81 / 20)
    np.testing.assert_allclose(parts_of(machine, [0.0, 0.0])['link_1'].points,
                               [[0, 0, 0], [0, 0, -L]], atol=TOL)
    np.testing.assert_allclose(parts_of(machine, [math.pi / 2, 0.0])['link_1'].points[1],
                               [L, 0, 0], atol=TOL)


@pytest.mark.parametrize('x_P', [None, 0.0, 12.5])
def test_ship_output_point_is_at_p(x_P):
    pr = problem('ship', None, (('x_P', x_P),) if x_P is not None else ())
    q = random_q('ship', np.random.default_rng(3))
    parts = parts_of(viz.Machine(pr.model, pr.params), q)
    north, east = pr.Phi(q)
    np.testing.assert_allclose(parts['output_point'].center, [east, north, 0.0], rtol=0,
                               atol=TOL * 1e3)   # positions of 500 m: 1e-12 relative
    np.testing.assert_allclose(parts['cg'].center, [q[1], q[0], 0.0], rtol=0, atol=TOL)


def test_ship_bow_points_along_the_heading_in_east_north_up():
    pr = problem('ship')
    hull = parts_of(viz.Machine(pr.model, pr.params), [0.0, 0.0, math.pi / 2])['hull']
    bow = hull.points[np.argmax(hull.points[:, 0])]        # heading east: bow at +x (east)
    assert bow[0] == pytest.approx(0.5 * pr.params['L']) and abs(bow[1]) < TOL


def test_aircraft_is_at_its_position_and_points_its_nose_along_its_attitude():
    pr = problem('aircraft')
    machine = viz.Machine(pr.model, pr.params)
    q = np.array([100.0, -50.0, -1000.0, 0.0, 0.0, math.pi / 2])   # heading east, level
    parts = parts_of(machine, q)
    np.testing.assert_allclose(parts['cg'].center, [-50.0, 100.0, 1000.0], atol=TOL)
    fus = parts['fuselage'].points
    nose = (fus[1] - fus[0]) / np.linalg.norm(fus[1] - fus[0])
    np.testing.assert_allclose(nose, [1.0, 0.0, 0.0], atol=TOL)
    climbing = parts_of(machine, [0, 0, -1000, 0.0, 0.3, 0.0])['fuselage'].points
    d = climbing[1] - climbing[0]
    assert math.atan2(d[2], d[1]) == pytest.approx(0.3, abs=TOL)    # nose up, north
    banked = parts_of(machine, [0, 0, -1000, 0.4, 0.0, 0.0])['wing']
    right_wing = banked.rotation[:, 1]                                # body y (right)
    assert right_wing[2] == pytest.approx(-math.sin(0.4), abs=TOL)    # right wing down


def test_aircraft_world_axes_are_a_proper_rotation_of_ned():
    assert np.linalg.det(viz_parts.NED_TO_WORLD) == pytest.approx(1.0)
    np.testing.assert_allclose(viz_parts.ned_to_world([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0])


def test_two_mass_masses_sit_at_their_coordinates():
    pr = problem('two_mass')
    parts = parts_of(viz.Machine(pr.model, pr.params), [0.2, 0.9])
    assert parts['mass_2'].center[0] == pytest.approx(pr.Phi(np.array([0.2, 0.9]))[0])
    assert parts['mass_1'].center[0] == pytest.approx(0.2)
    spring = parts['spring'].points
    assert spring[0, 0] == pytest.approx(0.2 + viz_sketches.MASS_SIZE / 2)
    assert spring[-1, 0] == pytest.approx(0.9 - viz_sketches.MASS_SIZE / 2)


@pytest.mark.parametrize('system,links', VARIANTS)
def test_the_path_starts_where_the_outputs_are_and_the_parts_stay_the_same(system, links):
    pr = problem(system, links)
    machine = viz.Machine(pr.model, pr.params)
    rng = np.random.default_rng(7)
    names = None
    for _ in range(3):
        q = q_for(system, links, rng)
        parts = machine.parts(q)
        here = machine.output_points(pr.Phi(q))[0]
        path = parts[-1]
        assert path.name == 'desired_path' and path.kind == 'line'
        np.testing.assert_allclose(path.points, [here, here], rtol=1e-12, atol=TOL)
        assert names is None or names == [p.name for p in parts]
        names = [p.name for p in parts]
        for p in parts:
            assert p.kind in viz_parts.KINDS and np.all(np.isfinite(p.outline()))
            assert np.all(p.size >= 0) and len(p.color) == 4


@pytest.mark.parametrize('system,links', VARIANTS)
def test_the_drawing_takes_the_models_phi_at_the_problems_parameters(system, links):
    """Machine.outputs is the model's Phi with the parameters as the Problem completes
    them (derived ones included: the ship's x_P), not the defaults."""
    other = {('ship', None): (('L', 80.0), ('B', 11.0)), ('elastic_arm', 2): (('l', (0.7, 0.4)),)}
    pr = problem(system, links, other.get((system, links), ()))
    machine = viz.Machine(pr.model, pr.params)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = q_for(system, links, rng)
        y = pr.Phi(q)
        np.testing.assert_allclose(machine.outputs(q), y, rtol=1e-13, atol=TOL)


def test_a_desired_path_is_drawn_through_the_world_points_of_the_outputs():
    pr = problem('ship')
    machine = viz.Machine(pr.model, pr.params)
    y = np.array([[0.0, 0.0], [100.0, 10.0], [200.0, 40.0]])
    path = machine.parts([0, 0, 0], desired_path=y)[-1]
    np.testing.assert_allclose(path.points, [[0, 0, 0], [10, 100, 0], [40, 200, 0]])


def test_wrong_shapes_are_refused_with_the_names():
    pr = problem('overhead_crane')
    machine = viz.Machine(pr.model, pr.params)
    with pytest.raises(ValueError, match=r'q must have 5 values \(s1, s2, l, theta1, theta2\)'):
        machine.parts([0.0, 1.0])
    with pytest.raises(ValueError, match=r'outputs must have 3 columns \(x, y, z\)'):
        machine.output_points(np.zeros((4, 2)))
    with pytest.raises(ValueError, match='bounds must have shape'):
        viz.Machine(pr.model, bounds=[0, 1])


@pytest.mark.parametrize('seed', range(4))
def test_quaternions_rotate_like_their_matrices(seed):
    rng = np.random.default_rng(seed)
    R = viz_parts.ned_rotation(*rng.uniform(-3, 3, size=3))
    x, y, z, w = viz_parts.quaternion(R)
    # the rotation matrix of the unit quaternion
    back = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    np.testing.assert_allclose(back, R, atol=1e-12)


def test_viz_imports_no_ros():
    import subprocess
    import sys
    code = ('import sys, ul_inverse.loop.drawing; bad = [m for m in sys.modules if m.startswith('
            '("rclpy", "visualization_msgs", "matplotlib"))]; print(bad); sys.exit(bool(bad))')
    assert subprocess.run([sys.executable, '-c', code]).returncode == 0


# --- markers ---------------------------------------------------------------------------------

class FakePublisher:
    def __init__(self, msg_type, topic):
        self.msg_type, self.topic, self.sent = msg_type, topic, []
        self.subscribers = 1        # a viewer is there, unless a test says otherwise

    def get_subscription_count(self):
        return self.subscribers

    def publish(self, msg):
        # a copy, as rclpy's publish serializes the message there: the publisher may reuse
        # its message objects for the next array
        self.sent.append(copy.deepcopy(msg))


class FakeNode:
    """What MarkerPublisher uses of an rclpy node: create_publisher (and of the publisher:
    publish, get_subscription_count)."""

    def __init__(self):
        self.publishers = []

    def create_publisher(self, msg_type, topic, qos, *, event_callbacks=None):
        pub = FakePublisher(msg_type, topic)
        self.publishers.append(pub)
        return pub


def marker_publisher(system='overhead_crane', links=None, **kw):
    from ul_inverse.ros.markers import MarkerPublisher
    pr = problem(system, links)
    node = FakeNode()
    return MarkerPublisher(node, pr.model, pr.params, **kw), node.publishers[0], pr


def test_markers_go_to_visualization_as_a_marker_array():
    from visualization_msgs.msg import MarkerArray
    _, pub, _ = marker_publisher()
    assert pub.topic == 'visualization' and pub.msg_type is MarkerArray


def test_every_array_is_complete_with_the_same_ids_and_one_deleteall_at_the_start():
    from visualization_msgs.msg import Marker
    mp, pub, pr = marker_publisher(period=0.0)
    rng = np.random.default_rng(1)
    for k in range(4):
        assert mp.publish(random_q('overhead_crane', rng), 1_000_000_000 + k * 5_000_000)
    arrays = [a.markers for a in pub.sent]
    assert [m.action for m in arrays[0][:1]] == [Marker.DELETEALL]
    adds = [a[1:] if k == 0 else a for k, a in enumerate(arrays)]
    n_parts = len(viz.Machine(pr.model).parts(np.array([0, 0, 1.0, 0, 0])))
    for k, markers in enumerate(adds):
        assert all(m.action == Marker.ADD for m in markers)
        assert [m.id for m in markers] == list(range(n_parts))
        assert {m.ns for m in markers} == {'overhead_crane'}
        assert all(m.header.frame_id == 'world' for m in markers)
        assert all((m.header.stamp.sec, m.header.stamp.nanosec) == (1, k * 5_000_000)
                   for m in markers)
    assert all(m.action != Marker.DELETEALL for a in arrays[1:] for m in a)


def test_payload_and_rope_markers_are_where_the_model_says():
    from visualization_msgs.msg import Marker
    mp, pub, pr = marker_publisher(period=0.0)
    q = np.array([1.5, -0.5, 3.0, 0.2, -0.1])
    mp.publish(q, 0)
    names = [p.name for p in mp.machine.parts(q)]
    markers = pub.sent[0].markers[1:]
    payload = markers[names.index('payload')]
    rope = markers[names.index('rope')]
    assert payload.type == Marker.SPHERE and rope.type == Marker.LINE_STRIP
    pos = payload.pose.position
    np.testing.assert_allclose([pos.x, pos.y, pos.z], pr.Phi(q), rtol=0, atol=TOL)
    np.testing.assert_allclose([[p.x, p.y, p.z] for p in rope.points],
                               [[1.5, -0.5, 0.0], pr.Phi(q)], rtol=0, atol=TOL)


def test_elastic_arm_link_markers_are_oriented_cylinders_between_the_joints():
    from visualization_msgs.msg import Marker
    mp, pub, pr = marker_publisher('elastic_arm', 2, period=0.0)
    q = np.array([0.4, 0.7, 0.45, 0.65])
    mp.publish(q, 0)
    parts = mp.machine.parts(q)
    names = [p.name for p in parts]
    link = pub.sent[0].markers[1:][names.index('link_2')]
    assert link.type == Marker.CYLINDER
    o = link.pose.orientation
    x, y, z, w = o.x, o.y, o.z, o.w
    axis = np.array([2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)])
    c = np.array([link.pose.position.x, link.pose.position.y, link.pose.position.z])
    ends = np.array([c - axis * link.scale.z / 2, c + axis * link.scale.z / 2])
    np.testing.assert_allclose(ends, parts[names.index('link_2')].points, atol=1e-12)
    assert link.scale.z == pytest.approx(pr.params['l'][1])


def test_ship_output_point_marker_is_at_p():
    mp, pub, pr = marker_publisher('ship', period=0.0)
    q = np.array([120.0, -40.0, 0.7])
    mp.publish(q, 0)
    names = [p.name for p in mp.machine.parts(q)]
    pos = pub.sent[0].markers[1:][names.index('output_point')].pose.position
    north, east = pr.Phi(q)
    np.testing.assert_allclose([pos.x, pos.y, pos.z], [east, north, 0.0], rtol=0, atol=TOL)


def test_the_desired_path_stays_until_a_new_one_comes():
    mp, pub, pr = marker_publisher(period=0.0)
    y = np.array([[0.0, 0.0, -4.0], [1.0, 0.5, -3.5], [2.0, 1.0, -3.0]])
    q = np.array([0.0, 0.0, 4.0, 0.0, 0.0])
    mp.publish(q, 0, desired_path=y)
    mp.publish(q, 10_000_000)
    first, second = (a.markers[-1] for a in pub.sent)
    assert [[p.x, p.y, p.z] for p in first.points] == y.tolist()
    assert [[p.x, p.y, p.z] for p in second.points] == y.tolist()


def test_arrays_are_throttled_to_the_period_of_the_stamps():
    mp, pub, _ = marker_publisher(period=0.04)
    q = np.array([0.0, 0.0, 4.0, 0.0, 0.0])
    sent = [mp.publish(q, k * 5_000_000) for k in range(41)]      # 0.2 s in 5 ms cycles
    assert sum(sent) == 6 and sent[0] and sent[8] and not sent[1]
    assert mp.publish(q, 0)        # time went back (a restart): at once


def test_nothing_is_built_or_sent_while_nobody_subscribes_then_the_first_array_clears():
    mp, pub, _ = marker_publisher(period=0.04)
    q = np.array([0.0, 0.0, 4.0, 0.0, 0.0])
    pub.subscribers = 0
    built = []
    real_build = mp.build
    mp.build = lambda *a, **k: built.append(1) or real_build(*a, **k)
    assert not any(mp.publish(q, k * 5_000_000) for k in range(20))
    assert not pub.sent and not built
    pub.subscribers = 1                 # a viewer joins: the next cycle sends, DELETEALL first
    assert mp.publish(q, 20 * 5_000_000)
    assert len(pub.sent) == 1 and pub.sent[0].markers[0].action == pub.sent[0].markers[0].DELETEALL


def test_the_path_markers_points_follow_each_new_path_and_only_then_are_rebuilt():
    mp, pub, pr = marker_publisher(period=0.0)
    q = np.array([0.0, 0.0, 4.0, 0.0, 0.0])
    y1 = np.array([[0.0, 0.0, -4.0], [1.0, 0.5, -3.0]])
    y2 = np.array([[0.0, 0.0, -4.0], [2.0, 0.5, -3.0], [2.0, 1.0, -2.0]])
    mp.publish(q, 0, desired_path=y1)
    held = mp._parts[-1].points
    mp.publish(q, 5_000_000)                    # the same path: its Point messages kept
    assert mp._parts[-1].points is held
    mp.publish(q, 10_000_000, desired_path=y2)  # a new one: new points
    assert mp._parts[-1].points is not held
    mp.publish(q, 15_000_000, desired_path=y1)  # and back
    paths = [[[p.x, p.y, p.z] for p in a.markers[-1].points] for a in pub.sent]
    assert paths == [y1.tolist(), y1.tolist(), y2.tolist(), y1.tolist()]


def test_stamps_may_be_time_messages():
    from builtin_interfaces.msg import Time
    mp, pub, _ = marker_publisher(period=0.0)
    mp.publish(np.array([0.0, 0.0, 4.0, 0.0, 0.0]), Time(sec=3, nanosec=7))
    assert {(m.header.stamp.sec, m.header.stamp.nanosec) for m in pub.sent[0].markers} == {(3, 7)}


def test_a_model_file_system_gets_its_outputs_drawn_as_a_point():
    from ul_inverse.paths import config_dir
    model = get_model(str(config_dir() / 'models' / 'planar_crane.yaml'))
    pr = Problem(model)
    machine = viz.Machine(model, pr.params)
    q = np.array([1.0, 3.0, 0.2])
    parts = parts_of(machine, q)
    assert list(parts) == ['output', 'desired_path']
    px, pz = pr.Phi(q)
    np.testing.assert_allclose(parts['output'].center, [px, pz, 0.0], atol=TOL)


def test_a_planned_path_runs_through_the_outputs_of_the_plan_at_most_max_points():
    mp, pub, pr = marker_publisher(period=0.0)
    plan = np.column_stack([np.linspace(0, 2, 501), np.linspace(0, 1, 501), np.full(501, 4.0),
                            np.linspace(0, 0.2, 501), np.zeros(501)])
    mp.set_planned_path(plan, max_points=50)
    mp.publish(plan[0], 0)
    path = np.array([[p.x, p.y, p.z] for p in pub.sent[0].markers[-1].points])
    assert len(path) == 50
    np.testing.assert_allclose(path[[0, -1]], [pr.Phi(plan[0]), pr.Phi(plan[-1])], atol=TOL)


def test_a_desired_path_of_other_outputs_is_refused():
    mp, _, _ = marker_publisher()
    with pytest.raises(ValueError, match=r'desired_path must have 3 columns \(x, y, z\)'):
        mp.set_desired_path(np.zeros((4, 2)))
