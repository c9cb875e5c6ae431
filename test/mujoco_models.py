"""MJCF (MuJoCo XML) models of the overhead crane and the elastic arm, written from the
energies in the models' docstrings and doc/models.md, sharing no code with ul_inverse: an
independent physics engine to check the project's M, Q and the inverse solutions against.

Every joint carries the name of the project's coordinate and every actuator the name of the
project's input, so a test maps qpos/qvel/ctrl by name (``joint_order``, ``actuator_order``).
No geoms: the bodies carry <inertial> elements, there is nothing to collide, and contacts,
joint damping, friction loss and limits are absent (MuJoCo's defaults), so the engine's
dynamics is M(q) qacc = B u - c(q, v) - g(q) alone.
"""
from __future__ import annotations

G = 9.81

OVERHEAD_CRANE = dict(m_g=100.0, m_t=10.0, m=100.0, J_w=0.1, rho=0.1)
ELASTIC_ARM_2 = dict(m=(1.0, 1.0), l=(0.5, 0.5), J=(0.05, 0.05), K=(100.0, 100.0))
ELASTIC_ARM_1 = dict(I=1.0, MgL=10.0, J=1.0, K=100.0)

# MuJoCo wants a positive mass and rotational inertia on every moving body. Where the model
# has a point mass (the payload) or a thin rod (no inertia about its own axis) the missing
# principal moments get this value: 1e-12 kg m^2 against m l^2 ~ 1e2..1e3 kg m^2 (crane) or
# m l^2 / 12 ~ 2e-2 kg m^2 (arm) shifts nothing above 1e-10 relative.
TINY_INERTIA = 1e-12


def _option(timestep: float, integrator: str, gravity: tuple[float, float, float]) -> str:
    gx, gy, gz = gravity
    return (f'  <option timestep="{timestep!r}" integrator="{integrator}" '
            f'gravity="{gx!r} {gy!r} {gz!r}">\n'
            '    <flag contact="disable" frictionloss="disable" limit="disable"/>\n'
            '  </option>\n')


def overhead_crane_xml(params: dict | None = None, *, timestep: float = 2.5e-4,
                       integrator: str = 'RK4') -> str:
    """The overhead crane (q = [s1, s2, l, theta1, theta2], u = [F1, F2, Mw]).

    T = 1/2 (m_g + m_t) s1'^2 + 1/2 m_t s2'^2 + 1/2 (J_w/rho^2) l'^2 + 1/2 m |r'|^2,
    r = (s1 + l sin th1 cos th2, s2 + l sin th2, -l cos th1 cos th2), V = m g r_z.

    world -> girder (slide s1 along x, mass m_g) -> trolley (slide s2 along y, mass m_t)
    -> payload (hinge theta1, hinge theta2, slide l, point mass m at the body origin).
    MuJoCo applies the joints of one body in order, each about/along its axis in the frame
    the previous ones left, so the payload sits at
    trolley + R(-e_y, th1) R(e_x, th2) (0, 0, -l) = trolley + l (sin th1 cos th2, sin th2,
    -cos th1 cos th2): theta1 turns about -y (a positive theta1 swings the payload to +x),
    theta2 about the once-turned x axis, and the rope slides along the twice-turned -z.
    The drum is the rope slide's armature J_w / rho^2; the drum torque Mw is an actuator of
    gear -1/rho on l (a positive Mw hoists, l shrinks)."""
    p = dict(OVERHEAD_CRANE, **(params or {}))
    tiny = TINY_INERTIA
    return (
        '<mujoco model="overhead_crane">\n'
        '  <compiler angle="radian" autolimits="true"/>\n'
        + _option(timestep, integrator, (0.0, 0.0, -G)) +
        '  <worldbody>\n'
        '    <body name="girder">\n'
        '      <joint name="s1" type="slide" axis="1 0 0"/>\n'
        f'      <inertial pos="0 0 0" mass="{p["m_g"]!r}" diaginertia="1 1 1"/>\n'
        '      <body name="trolley">\n'
        '        <joint name="s2" type="slide" axis="0 1 0"/>\n'
        f'        <inertial pos="0 0 0" mass="{p["m_t"]!r}" diaginertia="1 1 1"/>\n'
        '        <body name="payload">\n'
        '          <joint name="theta1" type="hinge" axis="0 -1 0"/>\n'
        '          <joint name="theta2" type="hinge" axis="1 0 0"/>\n'
        f'          <joint name="l" type="slide" axis="0 0 -1" '
        f'armature="{p["J_w"] / p["rho"] ** 2!r}"/>\n'
        f'          <inertial pos="0 0 0" mass="{p["m"]!r}" '
        f'diaginertia="{tiny!r} {tiny!r} {tiny!r}"/>\n'
        '          <site name="payload" pos="0 0 0"/>\n'
        '        </body>\n'
        '      </body>\n'
        '    </body>\n'
        '  </worldbody>\n'
        '  <actuator>\n'
        '    <motor name="F1" joint="s1" gear="1"/>\n'
        '    <motor name="F2" joint="s2" gear="1"/>\n'
        f'    <motor name="Mw" joint="l" gear="{-1.0 / p["rho"]!r}"/>\n'
        '  </actuator>\n'
        '</mujoco>\n')


def _rotor(name: str, J: float) -> str:
    """A rotor on its own hinge to the world: kinetic energy 1/2 J theta'^2 and nothing else
    (centre of mass on the axis, so no gravity torque; no carrier, so no gyroscopic term)."""
    return (f'    <body name="rotor_{name}">\n'
            f'      <joint name="{name}" type="hinge" axis="0 0 1"/>\n'
            f'      <inertial pos="0 0 0" mass="1" diaginertia="{J!r} {J!r} {J!r}"/>\n'
            '    </body>\n')


def _spring(link: str, motor: str, K: float) -> str:
    """1/2 K (theta - q)^2: a fixed tendon of length theta - q, rest length 0."""
    return (f'    <fixed name="spring_{link}" stiffness="{K!r}" springlength="0">\n'
            f'      <joint joint="{motor}" coef="1"/>\n'
            f'      <joint joint="{link}" coef="-1"/>\n'
            '    </fixed>\n')


def elastic_arm_2_xml(params: dict | None = None, *, timestep: float = 2.5e-4,
                      integrator: str = 'RK4') -> str:
    """The two-link elastic arm (q = [q1, q2, theta1, theta2], u = [tau1, tau2]).

    The arm moves in the MuJoCo x-y plane with gravity along -y; the hinges are about +z,
    so q1 is measured from +x (the horizontal) toward +y and q2 relative to link 1. Each link
    is a uniform rod along its body's x axis, centre at l_i/2, inertia m_i l_i^2/12 about
    the centre (about y and z; the rod's own x axis gets TINY_INERTIA). Rotors on their own
    hinges to the world (J_i), springs K_i between theta_i and q_i as fixed tendons, the
    motor torque tau_i on theta_i."""
    p = dict(ELASTIC_ARM_2, **(params or {}))
    (m1, m2), (l1, l2), (J1, J2), (K1, K2) = p['m'], p['l'], p['J'], p['K']
    tiny = TINY_INERTIA
    I1, I2 = m1 * l1 ** 2 / 12, m2 * l2 ** 2 / 12
    return (
        '<mujoco model="elastic_arm_2">\n'
        '  <compiler angle="radian" autolimits="true"/>\n'
        + _option(timestep, integrator, (0.0, -G, 0.0)) +
        '  <worldbody>\n'
        '    <body name="link1">\n'
        '      <joint name="q1" type="hinge" axis="0 0 1"/>\n'
        f'      <inertial pos="{l1 / 2!r} 0 0" mass="{m1!r}" '
        f'diaginertia="{tiny!r} {I1!r} {I1!r}"/>\n'
        f'      <body name="link2" pos="{l1!r} 0 0">\n'
        '        <joint name="q2" type="hinge" axis="0 0 1"/>\n'
        f'        <inertial pos="{l2 / 2!r} 0 0" mass="{m2!r}" '
        f'diaginertia="{tiny!r} {I2!r} {I2!r}"/>\n'
        f'        <site name="tip" pos="{l2!r} 0 0"/>\n'
        '      </body>\n'
        '    </body>\n'
        + _rotor('theta1', J1) + _rotor('theta2', J2) +
        '  </worldbody>\n'
        '  <tendon>\n'
        + _spring('q1', 'theta1', K1) + _spring('q2', 'theta2', K2) +
        '  </tendon>\n'
        '  <actuator>\n'
        '    <motor name="tau1" joint="theta1" gear="1"/>\n'
        '    <motor name="tau2" joint="theta2" gear="1"/>\n'
        '  </actuator>\n'
        '</mujoco>\n')


def elastic_arm_1_xml(params: dict | None = None, *, timestep: float = 2.5e-4,
                      integrator: str = 'RK4', mass: float = 2.0) -> str:
    """The one-link elastic arm (q = [q1, theta1], u = [tau1]): T = 1/2 I q1'^2 +
    1/2 J theta1'^2, V = -MgL cos q1 + 1/2 K (theta1 - q1)^2, q1 = 0 hanging down.

    The link is a body of ``mass`` whose centre hangs L = MgL / (mass g) below the hinge
    (-y, gravity along -y), so m g y_c = -MgL cos q1, with the inertia I - mass L^2 about
    its centre (so I about the hinge; needs mass L^2 < I)."""
    p = dict(ELASTIC_ARM_1, **(params or {}))
    L = p['MgL'] / (mass * G)
    Ic = p['I'] - mass * L ** 2
    if not Ic > 0:
        raise ValueError(f'mass {mass} puts the centre {L} m down: mass L^2 exceeds I')
    return (
        '<mujoco model="elastic_arm_1">\n'
        '  <compiler angle="radian" autolimits="true"/>\n'
        + _option(timestep, integrator, (0.0, -G, 0.0)) +
        '  <worldbody>\n'
        '    <body name="link1">\n'
        '      <joint name="q1" type="hinge" axis="0 0 1"/>\n'
        f'      <inertial pos="0 {-L!r} 0" mass="{mass!r}" diaginertia="{Ic!r} {Ic!r} {Ic!r}"/>\n'
        f'      <site name="centre" pos="0 {-L!r} 0"/>\n'
        '    </body>\n'
        + _rotor('theta1', p['J']) +
        '  </worldbody>\n'
        '  <tendon>\n'
        + _spring('q1', 'theta1', p['K']) +
        '  </tendon>\n'
        '  <actuator>\n'
        '    <motor name="tau1" joint="theta1" gear="1"/>\n'
        '  </actuator>\n'
        '</mujoco>\n')


def joint_order(model, names) -> list[int]:
    """qpos (= qvel, every joint here has one dof) addresses of the joints ``names``."""
    import mujoco
    return [int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)])
            for n in names]


def actuator_order(model, names) -> list[int]:
    """ctrl indices of the actuators ``names``."""
    import mujoco
    return [int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n)) for n in names]
