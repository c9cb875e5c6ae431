"""The plant in MuJoCo: the machine simulated by a physics engine that shares no code with
the inverse model, from the same URDF (or an MJCF file).

* ``mujoco_of``: a URDF model file's machine as a MuJoCo model, ``urdf.mechanics`` mapped
  onto ``MjSpec.from_file(URDF)`` (the mapping: its docstring);
* ``mjcf_model``: an MJCF file whose joints carry the model's coordinate names and whose
  actuators carry its input names (so a built-in system can run in MuJoCo too);
* ``MujocoSim``: ``PlantSim``'s interface (``q``, ``v``, ``x``, ``outputs``, ``advance``,
  ``set_gains``, ``steps``) over MuJoCo's RK4 (``mjINT_RK4``) at the step h = 1/rate, the
  input held over each step (``ctrl`` set once per ``mj_step``). The feedback is the same
  law as ``PlantSim``'s (``Gains``), here in numpy at the start of each step, from
  MuJoCo's qpos/qvel taken in the model's q, v order:
  u = u_ff + Kp (q_d - q) + Kd (v_d - v) + Ky (Phi(q_d) - Phi(q)) + Kyd (C(q_d) v_d - C(q) v);
  the outputs y = Phi(q) are the model's output map at MuJoCo's state (a sensor). A run
  that MuJoCo flags (a state it resets, an input beyond 1e10 it zeroes) raises
  FloatingPointError with MuJoCo's message, as PlantSim's non-finite state does; MuJoCo's
  warnings are kept in the process, not appended to MUJOCO_LOG.TXT in the working folder;
* ``make_engine``: the plant node's simulator, this one or ``PlantSim``, by its ``engine``.
"""
from __future__ import annotations

import math
import os

import casadi as ca
import numpy as np

from ..core import urdf
from ..core.limits import Limits
from ..core.model import ModelError
from ..core.problem import Problem
from .gains import Gains
from .settings import ENGINES
from .simulation import PlantSim, input_bounds

EPS_MASS = 1e-12      # MuJoCo refuses massless moving bodies and singular inertias: bound them
EPS_INERTIA = 1e-12


class EngineError(ValueError):
    """The MuJoCo plant cannot be built (no description, a bad file, a model it cannot
    simulate); the message is one line naming what and where."""


_WARNINGS: list[str] = []     # MuJoCo's latest warnings in this process (the last one last)


def _mujoco():
    """The mujoco module, its warnings kept in _WARNINGS (the latest 20) instead of appended
    to MUJOCO_LOG.TXT in the working directory."""
    import mujoco
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_keep_warning)
    return mujoco


def _keep_warning(message: str) -> None:
    _WARNINGS[:] = _WARNINGS[-19:] + [message.strip()]


def _one_line(exc: Exception) -> str:
    """MuJoCo's message (often several lines) as one."""
    return ' '.join(line.strip() for line in str(exc).splitlines() if line.strip()) or \
        type(exc).__name__


def _load(kind: str, path: str, loader):
    """loader(path), or a one-line EngineError naming the ``kind`` parameter and the file."""
    if not os.path.isfile(path):
        raise EngineError(f'{kind}: {path}: no such file')
    try:
        return loader(path)
    except Exception as exc:
        raise EngineError(f'{kind}: {path}: MuJoCo cannot load it: {_one_line(exc)}') from None


def mujoco_of(model, values=None, *, urdf_path: str = ''):
    """MuJoCo's model of the machine of a URDF model file at the parameter ``values``:
    ``urdf.mechanics`` mapped onto MjSpec.from_file(URDF) (``urdf_path``: another URDF of the
    same joints, default the model file's). Returns (MjModel, dof addresses, qpos addresses)
    of q in model order.

    reflected_inertia -> joint armature; damping -> joint damping (MuJoCo reads the URDF's
    <dynamics damping> itself); a one-joint spring -> joint stiffness and springref; a
    spring between joints -> a fixed tendon (coefficients +1 on `to`, -1 on the joint) with
    stiffness and springlength = rest; an input -> a motor actuator on its joint with gear =
    input_scale (named as the input); gravity -> option.gravity; mass_<link> -> body mass
    (inertia scaled with it). Massless links and zero inertias get EPS (MuJoCo's compiler
    refuses them). Fixed joints are fused by MuJoCo at compile (a fixed payload becomes part
    of its rope body). MuJoCo turns a URDF <limit> into a joint range and its effort into a
    joint actuator force range (the torque saturates there); both are dropped, as the
    inverse model knows no limits; geoms and meshes are dropped (mesh files are not opened)
    and contacts off (the model has none)."""
    mujoco = _mujoco()
    mech = urdf.mechanics(model, values)
    path = urdf_path or mech['urdf']
    spec = _load('urdf', path, mujoco.MjSpec.from_file)
    spec.option.gravity = mech['gravity']
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    for element in list(spec.geoms) + list(spec.meshes):    # meshes: files never opened
        spec.delete(element)
    _set_inertias(spec, mech)
    _add_mechanics(mujoco, spec, mech, path)
    try:
        m = spec.compile()
    except Exception as exc:
        raise EngineError(f'urdf: {path}: MuJoCo cannot compile it: {_one_line(exc)}') \
            from None
    return (m,) + _addresses(m, model, mech['joints'], f'urdf: {path}')


def _set_inertias(spec, mech: dict) -> None:
    """The bodies' masses from the parameters (inertia scaled with them); EPS where zero."""
    for body in spec.bodies[1:]:
        full = np.array(body.fullinertia, dtype=float)
        if not np.isfinite(full[0]):
            full = np.zeros(6)
        if body.name in mech['masses']:
            full = full * (mech['masses'][body.name] / body.mass)
            body.mass = mech['masses'][body.name]
        body.mass = max(body.mass, EPS_MASS)
        full[:3] += EPS_INERTIA
        body.fullinertia = full
        body.explicitinertial = True


def _add_mechanics(mujoco, spec, mech: dict, path: str) -> None:
    """Armature, damping, springs (joint or tendon) and motors onto the spec's joints; the
    URDF's joint ranges and force ranges dropped (see mujoco_of)."""
    joints = {j.name: j for j in spec.joints}
    missing = [jn for jn in mech['joints'] if jn not in joints]
    if missing:
        raise EngineError(f'urdf: {path}: no joint {missing[0]!r} (the model\'s joints: '
                          f'{", ".join(mech["joints"])})')
    for jn, J in mech['reflected_inertia'].items():
        joints[jn].armature = J
    for jn, c in mech['damping'].items():
        joints[jn].damping = [c, 0, 0]
    for s in mech['springs']:
        if s['to'] is None:
            joints[s['joint']].stiffness = [s['stiffness'], 0, 0]
            joints[s['joint']].springref = s['rest']
        else:
            tendon = spec.add_tendon(name=f"spring_{s['joint']}_{s['to']}")
            tendon.wrap_joint(s['to'], 1.0)
            tendon.wrap_joint(s['joint'], -1.0)
            tendon.stiffness = [s['stiffness'], 0, 0]
            tendon.springlength = [s['rest'], s['rest']]
    for u, a in mech['inputs'].items():
        act = spec.add_actuator(name=u, target=a['joint'], trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gear = [a['scale'], 0, 0, 0, 0, 0]
        act.gainprm = [1.0] + [0.0] * 9
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    for joint in spec.joints:        # URDF <limit> becomes a range and an actuator force range
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE


def mjcf_model(model, path: str):
    """An MJCF file as the machine of ``model``: a 1-dof joint (hinge or slide) per
    coordinate, named as the coordinate, and an actuator per input, named as the input
    (its gear the input's factor), nothing else moving. MuJoCo's own file: its masses,
    gravity and options are the plant's (the model's parameters do not reach it)."""
    mujoco = _mujoco()
    m = _load('mjcf', path, mujoco.MjModel.from_xml_path)
    return (m,) + _addresses(m, model, list(model.q_names), f'mjcf: {path}')


def _addresses(m, model, joints: list[str], where: str) -> tuple[list[int], list[int]]:
    """(dof, qpos addresses) of ``joints`` (q in model order) in ``m``; its actuators must
    be the model's inputs, its degrees of freedom exactly these joints."""
    mujoco = _mujoco()
    names = [m.joint(i).name for i in range(m.njnt)]
    one_dof = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    for jn in joints:
        if jn not in names:
            raise EngineError(f'{where}: no joint {jn!r} (the model\'s coordinates: '
                              f'{", ".join(joints)})')
        if int(m.jnt_type[m.joint(jn).id]) not in one_dof:
            raise EngineError(f'{where}: joint {jn!r} is not a hinge or slide joint')
    if m.nv != len(joints):
        raise EngineError(f'{where}: {m.nv} degrees of freedom, the model has {len(joints)} '
                          f'({", ".join(joints)})')
    actuators = [m.actuator(i).name for i in range(m.nu)]
    if sorted(actuators) != sorted(model.u_names):
        raise EngineError(f'{where}: actuators [{", ".join(actuators)}], the model\'s inputs '
                          f'are [{", ".join(model.u_names)}]')
    return ([int(m.joint(jn).dofadr[0]) for jn in joints],
            [int(m.joint(jn).qposadr[0]) for jn in joints])


def engine_model(problem: Problem, *, urdf_path: str = '', mjcf_path: str = ''):
    """(MjModel, dof, qpos addresses, what it is from) of the plant ``problem`` (its
    parameters): the MJCF file if given, else the URDF model file's machine (``urdf_path``
    overriding its URDF). One-line EngineError where there is none or the model cannot be
    simulated."""
    model = problem.model
    if not problem.sym.identity_A:
        raise EngineError(f'engine mujoco: {model.name} has q\' = A(q) v (body velocities); '
                          'the MuJoCo plant takes q\' = v (use engine:=model)')
    if mjcf_path:
        own = sorted(k for k, v in problem.params.items()
                     if v != model.parameter_values().get(k))
        if own:
            raise EngineError(f'mjcf: {mjcf_path}: the model\'s parameters ({", ".join(own)}) '
                              'do not reach an MJCF file: set them in the file')
        return mjcf_model(model, mjcf_path) + (f'mjcf {mjcf_path}',)
    try:
        path = urdf_path or urdf.mechanics(model)['urdf']
        return mujoco_of(model, problem.params, urdf_path=path) + (f'urdf {path}',)
    except ModelError:
        raise EngineError(f'engine mujoco: {model.name} is a built-in system with no URDF: '
                          'give system:=<a URDF model file> or mjcf:=<file> (joints named '
                          f'{", ".join(model.q_names)}; actuators {", ".join(model.u_names)})'
                          ) from None


def check_engine(engine: str, urdf_path: str, mjcf_path: str) -> None:
    """The plant's engine settings together: a known engine; urdf or mjcf only with
    mujoco, and not both."""
    if engine not in ENGINES:
        raise EngineError(f'engine: {engine!r} is not one of {", ".join(ENGINES)}')
    if engine != 'mujoco' and (urdf_path or mjcf_path):
        raise EngineError(f'{"urdf" if urdf_path else "mjcf"}: only with engine:=mujoco '
                          f'(engine is {engine})')
    if urdf_path and mjcf_path:
        raise EngineError('urdf and mjcf: give one of them, not both')


class OutputRates:
    """(y, y') = (Phi(q), C(q) v) of the plant's model at its parameters, evaluated through
    a CasADi function buffer (a call from numpy arrays costs ~2 us, not the ~300 us of
    converting them to DM)."""

    def __init__(self, problem: Problem):
        sym = problem.sym
        f = ca.Function('y_yd', [sym.s.q, sym.s.v, sym.pvec],
                        [sym.Phi, ca.mtimes(sym.C, sym.s.v)])
        n, m = problem.model.n, problem.model.m
        self._q, self._v, self._p = np.zeros(n), np.zeros(n), np.array(problem.p, float)
        self._y, self._yd = np.zeros(m), np.zeros(m)
        self._buf, self._eval = f.buffer()
        for i, a in enumerate((self._q, self._v, self._p)):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate((self._y, self._yd)):
            self._buf.set_res(i, memoryview(a))

    def __call__(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        self._q[:], self._v[:] = q, v
        self._eval()
        return self._y.copy(), self._yd.copy()


class MujocoSim:
    """The simulated machine in MuJoCo (see the module docstring): ``PlantSim``'s
    interface; the model (``problem``, the plant's parameters) gives the output map, the
    gains' law and, for a URDF model file, the machine's description."""

    def __init__(self, problem: Problem, q0: np.ndarray, v0: np.ndarray, *, h: float,
                 gains: Gains | None = None, urdf_path: str = '', mjcf_path: str = '',
                 limits: Limits | None = None):
        mujoco = _mujoco()
        if not (h > 0 and math.isfinite(h)):
            raise ValueError(f'the integration step must be positive, got {h!r}')
        self.problem, self.h = problem, float(h)
        self.n, self.m = problem.model.n, problem.model.m
        self.mj, self.dof, self.qadr, self.source = engine_model(
            problem, urdf_path=urdf_path, mjcf_path=mjcf_path)
        self.mj.opt.timestep = self.h
        self.mj.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
        # index arrays (a list would be converted at every use)
        self.dof, self.qadr = np.asarray(self.dof, np.intp), np.asarray(self.qadr, np.intp)
        self.act = np.array([self.mj.actuator(u).id for u in problem.model.u_names], np.intp)
        self.data = mujoco.MjData(self.mj)
        self.data.qpos[self.qadr] = np.asarray(q0, float)
        self.data.qvel[self.dof] = np.asarray(v0, float)
        mujoco.mj_forward(self.mj, self.data)
        self._yv = OutputRates(problem)
        # MuJoCo resets a state that blows up and zeroes an input beyond 1e10: both warn
        self._bad = [int(w) for w in (mujoco.mjtWarning.mjWARN_BADQACC,
                                      mujoco.mjtWarning.mjWARN_BADQVEL,
                                      mujoco.mjtWarning.mjWARN_BADQPOS,
                                      mujoco.mjtWarning.mjWARN_BADCTRL)]
        self.bounds = input_bounds(problem.model, limits)     # saturation, as PlantSim's
        self.saturated = np.zeros(self.m, dtype=np.int64)
        self.set_gains(gains or Gains.zeros(self.n, self.m))
        self.steps = 0

    def set_gains(self, gains: Gains) -> None:
        self.gains = gains
        self._outputs_fed_back = bool(np.any(gains.Ky) or np.any(gains.Kyd))

    @property
    def q(self) -> np.ndarray:
        return self.data.qpos[self.qadr].copy()

    @property
    def v(self) -> np.ndarray:
        return self.data.qvel[self.dof].copy()

    @property
    def x(self) -> np.ndarray:
        return np.concatenate([self.q, self.v])

    def outputs(self) -> np.ndarray:
        return self.problem.Phi(self.q)

    def advance(self, u_ff: np.ndarray, q_d: np.ndarray, v_d: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """len(u_ff) steps; row j of the arguments is the reference at the start of step j.
        Returns (states after each step (N, 2n), inputs applied (N, m))."""
        mujoco = _mujoco()
        U_ff, Qd, Vd = (np.atleast_2d(np.asarray(a, float)) for a in (u_ff, q_d, v_d))
        steps = len(U_ff)
        X, U = np.empty((steps, 2 * self.n)), np.empty((steps, self.m))
        d, g = self.data, self.gains
        warned = sum(d.warning[w].number for w in self._bad)
        del _WARNINGS[:]
        for j in range(steps):
            q, v = d.qpos[self.qadr], d.qvel[self.dof]
            U[j] = U_ff[j] + g.Kp @ (Qd[j] - q) + g.Kd @ (Vd[j] - v)
            if self._outputs_fed_back:
                y_d, yd_d = self._yv(Qd[j], Vd[j])
                y, yd = self._yv(q, v)
                U[j] += g.Ky @ (y_d - y) + g.Kyd @ (yd_d - yd)
            u = np.minimum(np.maximum(U[j], self.bounds[0]), self.bounds[1])
            self.saturated += u != U[j]
            U[j] = u
            d.ctrl[self.act] = u
            mujoco.mj_step(self.mj, d)
            X[j, :self.n], X[j, self.n:] = d.qpos[self.qadr], d.qvel[self.dof]
        if not np.all(np.isfinite(X)) or sum(d.warning[w].number for w in self._bad) > warned:
            what = _WARNINGS[-1] if _WARNINGS else 'a non-finite state'
            raise FloatingPointError(f'the simulation diverged after {self.steps} steps '
                                     f'(MuJoCo: {what})')
        self.steps += steps
        return X, U


def make_engine(problem: Problem, engine: str, q0, v0, *, h: float, gains: Gains,
                limits: Limits | None, urdf_path: str = '', mjcf_path: str = ''):
    """(simulator, note for the log) of the plant's ``engine``: ``PlantSim`` (the model's
    RK4) or ``MujocoSim``, the engine settings checked first (``check_engine``)."""
    check_engine(engine, urdf_path, mjcf_path)
    if engine == 'model':
        return PlantSim(problem, q0, v0, h=h, gains=gains, limits=limits), 'RK4'
    sim = MujocoSim(problem, q0, v0, h=h, gains=gains, urdf_path=urdf_path,
                    mjcf_path=mjcf_path, limits=limits)
    return sim, f'MuJoCo RK4 ({sim.source})'
