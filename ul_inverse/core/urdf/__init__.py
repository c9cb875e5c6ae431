"""Models from a URDF: the machine's kinematic tree is the model.

A model file (YAML, README "Your own system") that says ``urdf: PATH`` instead of energies::

    urdf: arm.urdf                         # relative to this file; plain URDF (xacro is not run)
    joints: [j1, j2, j3, p1, p2]           # optional: the order of q (default: the URDF's)
    actuated: {j1: tau1, j2: tau2, j3: tau3}   # an effort input per joint (force | torque)
    outputs:
      x: {link: payload, axis: x, point: [0, 0, 0]}   # a point fixed in a link, its
      z: {link: payload, axis: z}                     #   coordinate in the root frame
      w: {joint: j4}                                  # or a joint's position
    # optional:
    parameters: {J_w: 0.1, rho: 0.1}       # as in model files; usable in the values below
    reflected_inertia: {l: "J_w/rho**2"}   # a drum or motor rotor seen at the joint
    springs: {j1: [stiffness, rest],       # 1/2 k (q_j1 - rest)^2, or between two joints:
              q1: {to: theta1, stiffness: 100, rest: 0}}   # 1/2 k (q_theta1 - q_q1 - rest)^2
    damping: {j1: 0.5}                     # viscous, per joint (default: the URDF's
                                           #   <dynamics damping>); Coulomb friction is not modelled
    input_scale: {Mw: "-1/rho"}            # the generalized force of an input is factor * u
    gravity: 9.81                          # along -z of the root frame, or [gx, gy, gz]
    margins, nominal, start, name, description: as in model files (a nominal expression may
                                           #   use the coordinates given before it, too)

Every non-fixed joint that is not actuated is passive. q and v are the joint positions and
rates (revolute and continuous: angle; prismatic: displacement), u in ``actuated`` order.
Parameters: those of the file, ``g`` (the magnitude of gravity) and ``mass_<link>`` for
every moving link with mass (its inertia tensor scales with it), so a plant can carry
another payload (``mass_payload:=110``). Margin expressions may use the coordinates,
``<joint>_dot``, ``<joint>_ddot``, the inputs, the parameters and the outputs with their
``_dot`` and ``_ddot``.

The dynamics: our own symbolic forward kinematics (CasADi SX) over the tree, T = sum over
links 1/2 m v_c.v_c + 1/2 w.I w (w and I in the link frame: the angular velocity by the
joint recursion, I the URDF's tensor turned from its inertial frame) with the URDF's joint
origins and axes, plus 1/2 J q'^2 for reflected inertia; V = -sum m g.r_c + springs;
R = 1/2 d q'^2; fed to ``model.lagrange`` as the model files are, so M, Q, C, the exact
Jacobians, the compiled kernel, analyze, the nodes and the bags are those of any model.
Why not a rigid-body library's dynamics (Pinocchio via casadi-kin-dyn, or a symbolic
recursive Newton-Euler): the existing Lagrange path already turns T and V into M and Q with
exact derivatives, so forward kinematics is all that is new (about 100 lines), with no
compiled dependency; the expressions are as small as hand-written ones (the URDF crane's
kernel runs at the built-in's speed).

The parsing: ``urdfdom_py`` (module ``urdf_parser_py``), the URDF parser of ROS itself
(ros/urdf_parser_py, its ROS 2 release line 1.2, on PyPI needing only lxml and PyYAML):
it reads the URDF XML spec as a ROS user's tools do, imports in ~60 ms and pulls nothing
heavy (yourdfpy needs trimesh[easy]: ~30 packages, 375 MB, 1.2 s to import; the PyPI
package named ``urdf-parser-py`` is a 0.0.4 release of 2021). The XML is read
first by lxml with entities, DTDs, network and processing instructions off; a DOCTYPE or
xacro markup is refused; meshes and other referenced files are never opened.

Bad files fail at load with one line (ModelError) naming the file, the line and what is
wrong: a missing link, a cycle or a second root, a moving link that carries nothing (zero
mass, no inertia, no reflected inertia: M would be singular), negative mass, an
``actuated`` joint or an output link that does not exist, floating/planar/mimic joints, and
structures outside the method's class (m >= n, or rank [C; B] < n at generic states).

Built models are cached in the process by the contents of the model file and the URDF (a
second load returns the same Model, so its symbolic derivation and kernel are reused too).

The modules: ``tree`` reads the URDF into a checked kinematic tree, ``spec`` reads the model
file's keys against it, ``kinematics`` writes the links' frames in CasADi, ``energies`` the
equations, ``build`` makes and checks the Model; this one loads, caches and answers
``mechanics``.
"""
from __future__ import annotations

import hashlib
import os
import threading
import time
from typing import Any

import yaml

from ..files import InputError
from ..model import Model, ModelError
from ..modelfile import Text, _fail, read_mapping
from .build import build

KEYS = {'name', 'description', 'urdf', 'joints', 'actuated', 'outputs', 'parameters',
        'reflected_inertia', 'springs', 'damping', 'input_scale', 'gravity', 'margins',
        'nominal', 'start'}
MAX_URDF_BYTES = 16 * 1024 * 1024

_LOCK = threading.Lock()
_MODELS: dict[tuple[str, str, str], Model] = {}
STATS = {'builds': 0, 'hits': 0, 'last_build_s': 0.0}
_MECHANICS: dict[int, Any] = {}
_URDF_OF: dict[tuple[str, str], tuple[str, int]] = {}   # model file -> (URDF, line)


# --- entry points --------------------------------------------------------------------------

def is_urdf_model(path: str) -> bool:
    """Whether ``path`` is a model file with a top-level ``urdf:`` key (or a URDF itself,
    which load_urdf_model refuses with a hint). False for anything unreadable: the ordinary
    model-file loader then reports it."""
    if str(path).lower().endswith(('.urdf', '.xacro')):
        return True
    try:
        with open(path, 'rb') as f:
            raw = f.read(4 * 1024 * 1024)
        if (os.path.realpath(path), hashlib.sha256(raw).hexdigest()) in _URDF_OF:
            return True
        node = yaml.compose(raw.decode('utf-8'), Loader=yaml.SafeLoader)
    except Exception:
        return False
    return isinstance(node, yaml.MappingNode) and any(
        isinstance(k, yaml.ScalarNode) and k.value == 'urdf' for k, _ in node.value)


def load_urdf_model(path: str) -> Model:
    """The Model of the model file at ``path`` (which names a URDF); cached by contents.
    Any problem: ModelError (InputError for an unreadable model file), one line."""
    try:
        return _load(str(path))
    except (ModelError, InputError) as exc:
        message = ' '.join(str(exc).split())
        if message == str(exc):
            raise
        raise type(exc)(message) from None


def _load(path: str) -> Model:
    if path.lower().endswith(('.urdf', '.xacro')):
        raise ModelError(f'{path}: a URDF alone is not a model: write a model file (YAML) with '
                         '`urdf: PATH`, `actuated:` and `outputs:` (README, "Your own system")')
    raw = _read(path, 'model file', InputError)
    file_key = (os.path.realpath(path), hashlib.sha256(raw).hexdigest())
    doc = lines = None
    if file_key in _URDF_OF:             # this model file was read before: no YAML parse
        urdf_path, urdf_line = _URDF_OF[file_key]
    else:
        doc, lines = _yaml(path, raw)
        if 'urdf' not in doc:
            raise ModelError(f'{path}: missing key \'urdf\'')
        urdf_text = doc['urdf']
        if not isinstance(urdf_text, Text) or not isinstance(urdf_text.value, str) or not urdf_text.value:
            raise _fail(path, lines['urdf'], "'urdf' must be the path of a URDF file")
        urdf_path = os.path.join(os.path.dirname(os.path.abspath(path)), urdf_text.value)
        urdf_line = urdf_text.line
        if urdf_text.value.lower().endswith('.xacro'):
            raise _fail(path, urdf_line, f'urdf: {urdf_text.value} is a xacro file: xacro is '
                        'not run here; expand it first (xacro FILE.xacro > FILE.urdf)')
    try:
        urdf_raw = _read(urdf_path, 'URDF', ModelError)
    except ModelError as exc:
        raise _fail(path, urdf_line, f'urdf: {exc}') from None
    key = file_key + (hashlib.sha256(urdf_raw).hexdigest(),)
    with _LOCK:
        if key in _MODELS:
            STATS['hits'] += 1
            return _MODELS[key]
    if doc is None:
        doc, lines = _yaml(path, raw)
    t0 = time.perf_counter()
    model, mechanics_of = build(path, doc, lines, urdf_path, urdf_raw)
    with _LOCK:
        _MECHANICS[id(model)] = mechanics_of
        _URDF_OF[file_key] = (urdf_path, urdf_line)
        _MODELS[key] = model
        STATS['builds'] += 1
        STATS['last_build_s'] = time.perf_counter() - t0
    return model


# --- reading -------------------------------------------------------------------------------

def _read(path: str, what: str, error: type) -> bytes:
    try:
        size = os.path.getsize(path)
        if size > MAX_URDF_BYTES:
            raise error(f'{path}: {what} too large ({size} bytes)')
        with open(path, 'rb') as f:
            return f.read()
    except OSError as exc:
        raise error(f'{path}: cannot read {what} ({exc.strerror or exc})') from None


def _yaml(path: str, raw: bytes) -> tuple[dict, dict]:
    doc, lines = read_mapping(path, raw, 'urdf, actuated, outputs')
    for k in doc:
        if k not in KEYS:
            raise _fail(path, lines.get(k, 1), f'unknown key {k!r} for a URDF model file '
                        f'(known: {", ".join(sorted(KEYS))})')
    return doc, lines


def mechanics(model: Model, values: dict[str, Any] | None = None) -> dict[str, Any]:
    """What a physics engine needs to simulate the same machine from the same URDF, at the
    parameter ``values`` (default: the model's): the URDF's path and root, the joints in q
    order, each input's joint and factor (generalized force = scale * u), the reflected
    inertia per joint (MuJoCo: joint armature), the viscous damping per joint (URDF's,
    overridden by the file's), the springs (to: None, a spring on one joint to its rest;
    else between two joints, 1/2 k (q_to - q_joint - rest)^2: a MuJoCo fixed tendon), the
    gravity vector and the link masses (mass_<link>; scale the link's inertia with it)."""
    if id(model) not in _MECHANICS:
        raise ModelError(f'{model.name}: not a model built from a URDF')
    return _MECHANICS[id(model)](model.parameter_values(values))
