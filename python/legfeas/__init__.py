"""legfeas: where a legged robot can put its centre of mass without slipping or exceeding a
joint-torque limit.

The engine is the Rust crate ``legfeas`` (the same numbers as the ``legfeas`` command line:
``legfeas eval``'s problems are validated by the same parser, with the same keys, defaults,
bounds and error messages). Arrays in and out are float64 numpy arrays; SI units, world z up,
polygons counter-clockwise.

Quick start::

    import legfeas
    hyq = legfeas.Robot.load("hyq")
    st = hyq.stance(trunk=[0, 0, 0.58], mu=0.7,
                    feet={"lf": [0.37, 0.33, 0], "rf": [0.37, -0.33, 0],
                          "lh": [-0.37, 0.33, 0], "rh": [-0.37, -0.33, 0]})
    r = legfeas.region(st, "feasible")
    r.status, r.area, r.vertices, r.margin()      # margin of the stance's own CoM

Objects: :class:`Robot` (a model), :class:`Stance` (a validated stance, IK done),
:class:`Region` (a CoM polygon and its questions), :class:`WrenchPolytopes`.
Functions: :func:`region`, :func:`regions` (batch, parallel, GIL released),
:func:`raw_stance`, :func:`global_region`, :func:`volume`, :func:`reachable_region`,
:func:`wrench_polytopes`, :func:`limit_cycles`, :func:`eval`, :func:`plan`, :func:`run`,
:func:`open_dataset`.

Errors: bad input raises :class:`InputError` (a ``ValueError``) naming the key and the fix;
numerical outcomes (``empty``, ``unbounded``, ``ik_unreachable``, ``solver_error``...) are
statuses, never exceptions.
"""

from __future__ import annotations

import os
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _legfeas as _n
from ._errors import Error, InputError

__all__ = [
    "Error",
    "InputError",
    "Robot",
    "Stance",
    "Region",
    "WrenchPolytopes",
    "region",
    "regions",
    "raw_stance",
    "global_region",
    "volume",
    "reachable_region",
    "wrench_polytopes",
    "limit_cycles",
    "eval",
    "plan",
    "run",
    "open_dataset",
    "shipped_models",
]


def __dir__() -> List[str]:
    """The package's API (``__all__``), not the names it imports for itself."""
    return sorted(__all__)

__version__ = _n.ENGINE_VERSION

Stance = _n.Stance
Stance.__doc__ = (
    "A validated stance: contacts, friction, actuation, the mass balanced; on a model, the "
    "IK solution (``status`` 'ok') or why there is none ('ik_unreachable', "
    "'ik_joint_limit', with ``detail``). Made by :meth:`Robot.stance`, :meth:`Robot.stances` "
    "or :func:`raw_stance`. Properties: status, detail, mass, com (3,), contacts (n×3), "
    "joint_positions (dict limb → array)."
)

ArrayLike = Union[np.ndarray, Sequence[float], Sequence[Sequence[float]]]


def _points(points: ArrayLike, name: str) -> "tuple[np.ndarray, bool]":
    """Points as a C-contiguous N×2 float64 array, and whether one point was given."""
    a = np.ascontiguousarray(points, dtype=np.float64)
    if a.ndim == 1:
        if a.shape[0] != 2:
            raise InputError(f"{name}: a point is [x, y]; got {a.shape[0]} numbers")
        return a.reshape(1, 2), True
    if a.ndim != 2 or a.shape[1] != 2:
        raise InputError(f"{name}: give an N × 2 array of points; got shape {a.shape}")
    return a, False


class Region:
    """A CoM region: a convex polygon (x, y of the CoM, world frame, m) and its status.

    ``status`` is 'ok', 'degenerate', 'empty', 'unbounded' (clipped to the box; ``rays``
    says where it goes on), 'max_solves', 'solver_error', or the stance's IK failure.
    """

    __slots__ = ("_r", "answer")

    def __init__(self, native: Any, answer: Optional[dict] = None):
        self._r = native
        #: The ``legfeas eval`` answer this region came from (global and reachable regions).
        self.answer = answer

    @property
    def kind(self) -> str:
        """'feasible', 'friction', 'actuation', 'global_feasible', 'reachable', ..."""
        return self._r.kind

    @property
    def status(self) -> str:
        """'ok', 'degenerate', 'empty', 'unbounded', 'max_solves', 'solver_error', or the
        stance's IK failure ('ik_unreachable', 'ik_joint_limit')."""
        return self._r.status

    @property
    def detail(self) -> Optional[str]:
        """What failed (IK: ``limb: status (joint)``), or ``None``."""
        return self._r.detail

    @property
    def vertices(self) -> np.ndarray:
        """The polygon, n × 2 float64, counter-clockwise, no repeated vertex (0 × 2 without)."""
        if self.answer is not None:
            v = np.asarray(self.answer.get("vertices", []), dtype=np.float64)
            return v.reshape(-1, 2)
        return self._r.vertices

    @property
    def outer_vertices(self) -> np.ndarray:
        """The outer polygon of the projection (the region lies between the two)."""
        return self._r.outer_vertices

    @property
    def area(self) -> float:
        """Area (m²) of the polygon; 0 without one."""
        if self.answer is not None and "area" in self.answer:
            return float(self.answer["area"])
        return self._r.area

    @property
    def outer_area(self) -> float:
        """Area (m²) of the outer polygon (0 when it is not bounded)."""
        return self._r.outer_area

    @property
    def solves(self) -> int:
        """LP/SOCP solves spent."""
        if self.answer is not None and "solves" in self.answer:
            return int(self.answer["solves"])
        return self._r.solves

    @property
    def rays(self) -> np.ndarray:
        """Recession directions (unit, CCW) of an unbounded region, k × 2."""
        return self._r.rays

    @property
    def com(self) -> Optional[np.ndarray]:
        """The stance's CoM (x, y) where known (model stances, raw ones given ``com``)."""
        return self._r.com

    @property
    def chebyshev_centre(self) -> "Optional[tuple[np.ndarray, float]]":
        """``(centre (2,), radius)`` of the largest inscribed disc, or ``None``."""
        return self._r.chebyshev_centre

    def margin(self, com: Optional[ArrayLike] = None) -> Union[float, np.ndarray]:
        """Signed distance (m) of the CoM to the region's boundary: positive inside.

        ``com``: one point [x, y] (returns a float), N × 2 points (returns N floats), or
        ``None`` for the stance's own CoM. NaN where there is no polygon.
        """
        if com is None:
            com = self.com
            if com is None:
                raise InputError("com: this region's stance has no CoM; give com=[x, y]")
        pts, one = _points(com, "com")
        d = self._r._margins(pts)
        return float(d[0]) if one else d

    def contains(self, points: ArrayLike, tol: float = 0.0) -> Union[bool, np.ndarray]:
        """Whether the point(s) lie inside the region or within ``tol`` (m) of it."""
        pts, one = _points(points, "points")
        b = self._r._contains(pts, float(tol))
        return bool(b[0]) if one else b

    def __repr__(self) -> str:
        return (
            f"Region({self.kind}, {self.status}, {len(self.vertices)} vertices, "
            f"area {self.area:.6f} m²)"
        )


class Robot:
    """A robot model: limbs (serial chains from the trunk to a foot), joint and torque
    limits, inertias.

    Load one with :meth:`Robot.load`; make a design variant with :meth:`with_overrides`.
    Instances are immutable and can be shared by threads.
    """

    __slots__ = ("_r",)

    def __init__(self, native: Any):
        self._r = native

    @staticmethod
    def load(source: Union[str, "os.PathLike[str]"], srdf: Optional[str] = None,
             name: Optional[str] = None) -> "Robot":
        """Load a robot.

        ``source``: a shipped model name (:func:`shipped_models`: 'hyq', 'anymal_c', 'go2',
        'h1', ...), the path of a model folder or its ``model.toml``, or a bare URDF
        (``.urdf``) or MJCF (``.xml``) file, imported in memory as ``legfeas model import``
        would (limbs from ``srdf`` when given, else detected; ``name`` defaults to the
        description's robot name). Raises :class:`InputError` naming the file and key.
        """
        return Robot(_n.Robot.load(os.fspath(source), srdf, name))

    def with_overrides(self, overrides: Mapping[str, Any]) -> "Robot":
        """The same robot with design overrides (a job's ``[model.overrides]`` keys, e.g.
        ``{"torque_scale": {"kfe": 0.35}}``, ``{"torque_max": {"lf_kfe": 80}}``); they
        replace any this robot had."""
        if not isinstance(overrides, Mapping):
            raise InputError("overrides: give a dict, e.g. {\"torque_scale\": {\"kfe\": 0.35}}")
        return Robot(self._r.with_overrides(dict(overrides)))

    @property
    def name(self) -> str:
        """The model's name (the sidecar's, or the description's robot name)."""
        return self._r.name

    @property
    def source(self) -> str:
        """What :meth:`load` was given (a name or a path)."""
        return self._r.source_path

    @property
    def trunk_link(self) -> str:
        """The description's link taken as the trunk (floating base)."""
        return self._r.trunk_link

    @property
    def mass(self) -> float:
        """Total mass (kg): trunk and limbs."""
        return self._r.mass

    @property
    def limbs(self) -> List[str]:
        """Limb names, model order."""
        return self._r.limbs

    @property
    def joints(self) -> List[str]:
        """Movable limb joint names, limb by limb in chain order."""
        return self._r.joints

    @property
    def limb_info(self) -> Dict[str, Dict[str, Any]]:
        """Per limb: ``joints``, ``foot_link``, ``default`` (joint positions), ``sole``."""
        return self._r.limb_info

    @property
    def limits(self) -> Dict[str, Dict[str, Any]]:
        """Per joint: ``lower``, ``upper`` (rad or m), ``torque_min``, ``torque_max``
        (N·m or N), ``limb``."""
        return self._r.limits

    @property
    def overrides(self) -> Dict[str, Any]:
        """The overrides in force (``{}`` without)."""
        return self._r.overrides

    @property
    def torque_source(self) -> str:
        """Where the torque limits come from (the URDF's efforts, an actuator table...)."""
        return self._r.torque_source

    def kinematics(self, q: Optional[Mapping[str, float]] = None) -> Dict[str, Any]:
        """Forward kinematics with the trunk at the identity: ``legfeas eval``'s kinematics
        answer, with arrays. ``q``: joint name → position (rad or m); the others stay at the
        default pose. Per limb: ``foot_position`` (3,), ``jacobian`` (3 × n), ``gravity_torque``, limits;
        and the whole-body ``com`` and ``mass``."""
        ans = self._r._kinematics(None if q is None else dict(q))
        return _arrays(ans)

    def stance(self, trunk: Union[ArrayLike, Mapping[str, Any]],
               feet: Mapping[str, Union[ArrayLike, Mapping[str, Any]]],
               mu: Optional[float] = None, *, payload: Union[None, float, Mapping[str, Any]] = None,
               gravity: Optional[ArrayLike] = None, external_force: Optional[ArrayLike] = None,
               external_torque: Optional[ArrayLike] = None,
               friction: Optional[Mapping[str, Any]] = None,
               tolerance: Optional[Mapping[str, Any]] = None, solver: Optional[str] = None,
               bounding_box: Optional[ArrayLike] = None) -> Stance:
        """A stance of this robot: trunk pose, footholds, friction; IK is solved here.

        ``trunk``: ``[x, y, z]`` (m, world) or ``{"position": [...], "rpy": [r, p, y]}``.
        ``feet``: limb name → foothold ``[x, y, z]`` (world, m), or a dict with
        ``position`` and any of ``mu``, ``normal``, ``kind`` ("point" or "line"),
        ``max_normal_force``. ``mu``: the friction coefficient of every foot that gives none.
        ``payload``: a mass (kg, at the trunk origin) or ``{"mass", "position"}`` (trunk frame).
        The other keys are ``legfeas eval``'s (SPEC §4.2), with its defaults.

        IK failure is not an error: the stance's ``status`` says it, and its regions carry it.
        """
        p, limbs = _model_problem("feasible", trunk, feet, mu, dict(
            payload=payload, gravity=gravity, external_force=external_force,
            external_torque=external_torque, friction=friction, tolerance=tolerance,
            solver=solver, bounding_box=bounding_box))
        return self._r._stance(p, limbs)

    def stances(self, trunk: Optional[Union[ArrayLike, Mapping[str, Any]]] = None,
                feet: Optional[Mapping[str, Union[ArrayLike, Mapping[str, Any]]]] = None,
                mu: Optional[float] = None, *, trunk_positions: Optional[ArrayLike] = None,
                trunk_rpys: Optional[ArrayLike] = None, payloads: Optional[ArrayLike] = None,
                **keys: Any) -> List[Stance]:
        """N stances at once (IK in parallel, GIL released): :meth:`stance`'s arguments for
        the common part, and per stance any of ``trunk_positions`` (N × 3), ``trunk_rpys``
        (N × 3) and ``payloads`` (N masses, kg; give ``payload={"mass": 0, "position": ...}``
        for where they sit). Row ``i`` of each is checked under its own key
        (``trunk_positions[i]``). ``trunk`` may be left out when ``trunk_positions`` gives
        every stance's position."""
        if feet is None:
            raise InputError("feet: give each stance limb's foothold, e.g. {\"lf\": [x, y, z], ...}")
        unknown = set(keys) - {"payload", "gravity", "external_force", "external_torque",
                               "friction", "tolerance", "solver", "bounding_box"}
        if unknown:
            raise InputError(f"{sorted(unknown)[0]}: not a stance key; see help(Robot.stance)")
        pos = None if trunk_positions is None else np.ascontiguousarray(trunk_positions, np.float64)
        rpy = None if trunk_rpys is None else np.ascontiguousarray(trunk_rpys, np.float64)
        pay = None if payloads is None else np.ascontiguousarray(payloads, np.float64)
        for k, a, nd in (("trunk_positions", pos, 2), ("trunk_rpys", rpy, 2), ("payloads", pay, 1)):
            if a is not None and a.ndim != nd:
                raise InputError(f"{k}: give a {'N × 3' if nd == 2 else 'length-N'} array; got shape {a.shape}")
        if trunk is None:
            if pos is None:
                raise InputError("trunk: give the trunk position [x, y, z], or trunk_positions (N × 3)")
            if pos.shape[0] == 0:
                return []
            # (Each stance's row replaces it: the first row stands in for the common part.)
            trunk = pos[0].tolist()
        p, limbs = _model_problem("feasible", trunk, feet, mu, keys)
        return self._r._stances(p, limbs, pos, rpy, pay)

    def __repr__(self) -> str:
        return repr(self._r)


def region(stance: Stance, kind: str = "feasible") -> Region:
    """The CoM region of a stance: ``kind`` = 'feasible' (friction and torque limits),
    'friction' (friction only) or 'actuation' (torque limits only). The GIL is released
    while it is computed."""
    return Region(_n.region(stance, kind))


def regions(stances: Iterable[Stance], kind: str = "feasible", threads: int = 0) -> List[Region]:
    """The regions of many stances, in parallel (``threads``: 0 for all cores), in order,
    with the GIL released; the same numbers as one :func:`region` call each."""
    return [Region(r) for r in _n.regions(list(stances), kind, threads)]


def raw_stance(mass: float, contacts: Sequence[Mapping[str, Any]], **keys: Any) -> Stance:
    """A stance from raw limb data (``legfeas eval`` §4.1): ``mass`` (kg) and contacts, each
    with ``position`` (3,), ``mu`` and optionally ``normal``, ``kind``,
    ``max_normal_force``, ``actuation`` = {``jacobian`` (3 × n), ``torque_max`` (n,),
    ``torque_min``, ``gravity_torque``, ``angular_jacobian``} and ``sole`` (k × 3). Other
    keys: ``gravity``, ``external_force``, ``external_torque``, ``com_height``, ``com``
    (for :meth:`Region.margin`), ``friction``, ``tolerance``, ``bounding_box``, ``solver``."""
    problem = {"mass": mass, "contacts": list(contacts)}
    problem.update(keys)
    return _n.raw_stance(problem)


def _arrays(x: Any) -> Any:
    """An eval answer with its numeric lists as float64 arrays (recursively)."""
    if isinstance(x, dict):
        return {k: _arrays(v) for k, v in x.items()}
    if isinstance(x, list) and x and all(
        isinstance(e, (int, float)) and not isinstance(e, bool) for e in x
    ):
        return np.asarray(x, dtype=np.float64)
    if isinstance(x, list) and x and all(isinstance(e, list) for e in x):
        try:
            a = np.asarray(x, dtype=np.float64)
            if a.ndim == 2:
                return a
        except (ValueError, TypeError):
            pass
        return [_arrays(e) for e in x]
    if isinstance(x, list):
        return [_arrays(e) for e in x]
    return x


def _model_problem(kind: str, trunk: Any, feet: Mapping[str, Any], mu: Optional[float],
                   keys: Dict[str, Any]) -> "tuple[dict, List[str]]":
    """The ``legfeas eval`` problem of a stance on a robot (the robot is its model) from the
    friendly arguments — ``feet`` as contacts, a bare trunk position or payload mass as their
    dicts, ``None`` keys left out — and each contact's limb, which the error paths name."""
    if not isinstance(feet, Mapping):
        raise InputError("feet: give a dict of limb name → foothold [x, y, z]")
    contacts = []
    for limb, f in feet.items():
        c = dict(f) if isinstance(f, Mapping) else {"position": f}
        c["limb"] = limb
        if "mu" not in c:
            if mu is None:
                raise InputError(f"feet.{limb}.mu: missing; give mu= (the friction "
                                 f"coefficient) or a \"mu\" per foot")
            c["mu"] = mu
        contacts.append(c)
    p = {"kind": kind, "trunk": dict(trunk) if isinstance(trunk, Mapping) else {"position": trunk},
         "contacts": contacts}
    keys = {k: v for k, v in keys.items() if v is not None}
    if isinstance(keys.get("payload"), (int, float)):
        keys["payload"] = {"mass": keys["payload"]}
    p.update(keys)
    return p, [str(limb) for limb in feet]


def global_region(robot: Robot, feet: Mapping[str, Any], mu: Optional[float] = None, *,
                  height: float, rpy: Optional[ArrayLike] = None, method: str = "sip",
                  region: str = "feasible", **keys: Any) -> Region:
    """The global region (thesis §5-3-3): every CoM for which some horizontal trunk
    placement at ``height`` (m) and orientation ``rpy`` is feasible, by ``method`` 'sip'
    (Alg. 3), 'grid', 'voronoi' or 'trace' (the boundary followed by membership, for regions
    that are not star-shaped), with that method's keys (``directions``, ``alpha``,
    ``epsilon``, ``max_iterations``, ``resolution``, ``samples``, ``seed``, ``refine``,
    ``start``, and SIP's ``area_rel`` and ``max_directions``) and the stance keys of
    :meth:`Robot.stance`. The returned region's ``vertices`` and ``area`` are the region
    itself, which need not be convex; its queries (``contains``, margins, Chebyshev disc) are
    those of the convex hull ``answer["hull"]`` (the thesis's G). ``answer`` is ``legfeas
    eval``'s answer: the bounds ``area_inner`` ≤ ``area`` ≤ ``area_outer`` with their
    polygons ``inner`` and ``outer``, and per-direction or per-sample details."""
    trunk = {"height": height}
    if rpy is not None:
        trunk["rpy"] = rpy
    if "start" in keys:
        trunk["start"] = keys.pop("start")
    p, limbs = _model_problem("global_region", trunk, feet, mu,
                              dict(keys, method=method, region=region))
    ans = robot._r._eval(p, limbs)
    return _polygon(ans, "global_" + ans.get("region", region), keys.get("solver"))


def _polygon(ans: dict, kind: str, solver: Optional[str]) -> Region:
    # The queries are on the convex hull (global regions carry it; reachable ones are convex).
    v = np.asarray(ans.get("hull", ans.get("vertices", [])), dtype=np.float64).reshape(-1, 2)
    return Region(_n._polygon_region(kind, ans["status"], v, solver), ans)


def volume(robot: Robot, feet: Mapping[str, Any], mu: Optional[float] = None, *,
           heights: Union[ArrayLike, Mapping[str, Any]], rpy: Optional[ArrayLike] = None,
           method: str = "sip", region: str = "feasible", **keys: Any) -> Dict[str, Any]:
    """The feasible volume (thesis §5-4): global regions at trunk ``heights`` (a list, or
    ``{"min", "max", "count"}``), their hull and its volume (m³). Returns ``legfeas eval``'s
    answer with arrays, each slice's ``region`` a :class:`Region`."""
    trunk: Dict[str, Any] = {}
    if rpy is not None:
        trunk["rpy"] = rpy
    hs = heights if isinstance(heights, Mapping) else list(np.asarray(heights, dtype=float))
    p, limbs = _model_problem("volume", trunk, feet, mu,
                              dict(keys, method=method, region=region, heights=hs))
    ans = robot._r._eval(p, limbs)
    out = _arrays(ans)
    for s, raw in zip(out.get("slices", []), ans.get("slices", [])):
        s["region"] = _polygon(raw, "global_" + ans.get("region", region), keys.get("solver"))
    return out


def reachable_region(robot: Robot, feet: Mapping[str, Any], *, height: float,
                     rpy: Optional[ArrayLike] = None, **keys: Any) -> Region:
    """The reachable region: every horizontal trunk position at ``height`` where IK reaches
    every foothold within the joint limits (rays: ``directions``, ``epsilon``,
    ``max_iterations``). Kinematics only: no friction, no torques."""
    trunk = {"height": height}
    if rpy is not None:
        trunk["rpy"] = rpy
    if "start" in keys:
        trunk["start"] = keys.pop("start")
    # Kinematics only: the problem's contacts still carry a mu, which it does not use.
    p, limbs = _model_problem("reachable_region", trunk, feet, 1.0, keys)
    ans = robot._r._eval(p, limbs)
    return _polygon(ans, "reachable", None)


class WrenchPolytopes:
    """The feasible wrench polytope (FWP), the capped contact wrench cone (CWC) and the
    actuation wrench polytope (AWP) of a set of contacts (thesis Ch. 4), in V form; the
    feasibility factor of any wrench against each (Eq. 4-38; > 1 outside, ≤ 1 inside)."""

    __slots__ = ("_w",)

    def __init__(self, native: Any):
        self._w = native

    def vertices(self, which: str = "fwp") -> np.ndarray:
        """Vertices, m × 6 (force N, torque N·m about the world origin)."""
        return self._w._vertices(which)

    def status(self, which: str = "fwp") -> str:
        """'ok' or why the polytope ``which`` ('fwp', 'cwc', 'awp') was not built."""
        return self._w._status(which)

    def factor(self, wrenches: ArrayLike, which: str = "fwp") -> Union[float, np.ndarray]:
        """Feasibility factors of wrenches (one 6-vector → float, N × 6 → N floats), in
        parallel; NaN where there is none (a failed polytope, a wrench off its span)."""
        w = np.ascontiguousarray(wrenches, dtype=np.float64)
        one = w.ndim == 1
        if one:
            w = w.reshape(1, -1)
        if w.ndim != 2 or w.shape[1] != 6:
            raise InputError(f"wrenches: give an N × 6 array; got shape {np.shape(wrenches)}")
        f = self._w._factors(which, w)
        return float(f[0]) if one else f

    @property
    def answer(self) -> Optional[dict]:
        """``legfeas eval``'s answer when built from a problem (``None`` from a stance)."""
        return self._w.answer

    def __repr__(self) -> str:
        return "WrenchPolytopes(" + ", ".join(
            f"{k}: {self.status(k)} {len(self.vertices(k))} vertices" for k in ("fwp", "cwc", "awp")
        ) + ")"


def wrench_polytopes(stance: Optional[Stance] = None, *,
                     contacts: Optional[Sequence[Mapping[str, Any]]] = None,
                     wrenches: Optional[ArrayLike] = None, **keys: Any) -> WrenchPolytopes:
    """The wrench polytopes of a stance's contacts (``stance``, IK solved; ``solver`` the
    only key) or of raw ``contacts`` (``legfeas eval``'s wrench_polytope problem: contacts
    with actuation or ``max_normal_force``, ``friction``, ``centre``, ``solver``; its
    ``wrenches`` rated in the ``answer``)."""
    if (stance is None) == (contacts is None):
        raise InputError("stance, contacts: give one of them")
    if stance is not None:
        return WrenchPolytopes(_n._stance_wrench_polytopes(stance, keys.pop("solver", None)))
    p = {"contacts": list(contacts),
         "wrenches": [] if wrenches is None else np.asarray(wrenches, dtype=float).reshape(-1, 6)}
    p.update(keys)
    return WrenchPolytopes(_n._wrench_polytopes(p))


def limit_cycles(stance_times: ArrayLike, **parameters: Any) -> List[Dict[str, Any]]:
    """Limit cycles of the planar bounding model (thesis Ch. 3) for each stance time (s):
    the model's parameters as keywords (``legfeas eval``'s limit_cycle keys, with its
    defaults; ``fd_epsilon`` adds the finite-difference Jacobian). One dict per stance time
    (status, orbit, eigenvalues, ...), arrays as numpy arrays."""
    p = {"kind": "limit_cycle", "stance_times": np.asarray(stance_times, dtype=float).ravel()}
    p.update(parameters)
    return _arrays(eval(p)["cycles"])


def eval(problem: Mapping[str, Any], base: Optional[str] = None) -> Dict[str, Any]:
    """``legfeas eval`` in process: the problem as a dict (the JSON contract, SPEC §4;
    numpy arrays allowed), the answer as a dict (lists, as the JSON). Models by shipped name
    or by path relative to ``base`` (default: the working directory)."""
    return _n.eval(dict(problem), base)


def plan(job: Union[str, "os.PathLike[str]"]) -> Dict[str, Any]:
    """A job file's plan (``legfeas plan``): name, output, tasks, chunks, chunk_size,
    fingerprint, model, notes, and ``text`` (what the command prints)."""
    return _n.plan(os.fspath(job))


def run(job: Union[str, "os.PathLike[str]"], threads: int = 0, output: Optional[str] = None,
        progress: Optional[Callable[[int], Any]] = None, restart: bool = False,
        shard: "tuple[Optional[int], int]" = (None, 1)) -> Dict[str, Any]:
    """Run (or resume) a job file (``legfeas run``): the Parquet dataset in ``output`` (or
    the job's ``output``), the same bytes as the command line's.

    ``threads``: 0 for all cores; a count bounds the rows and the planning of CVT and
    adaptive samples alike.

    ``progress``: called on this thread with the number of tasks finished since its last
    call (tqdm-compatible: ``progress=bar.update`` with ``total=plan(job)["tasks"]``); tasks
    count as finished when written, which each thread does per ~0.5 s of work and at the end.
    Ctrl-C (KeyboardInterrupt), or an exception from ``progress``, stops the run cleanly
    after the chunk in progress on each thread (what the threads computed is written first):
    finished chunks are kept and the next ``run`` resumes. ``shard=(index, count)`` runs one
    shard; with ``(None, count)`` the index comes from the scheduler, as ``legfeas run
    --shard-count N`` takes it (``SLURM_ARRAY_TASK_ID``, ``JOB_COMPLETION_INDEX``,
    ``AWS_BATCH_JOB_ARRAY_INDEX``, ``HQ_TASK_ID``; 0 when none is set). Returns the summary: output, chunks, skipped_chunks, tasks, rows, by_status,
    too_many_failures, hint."""
    return _n.run(os.fspath(job), threads, None if output is None else os.fspath(output),
                  restart, None if shard[0] is None else int(shard[0]), int(shard[1]), progress)


def open_dataset(path: Union[str, "os.PathLike[str]"], table: Optional[str] = None,
                 as_polars: bool = False) -> Any:
    """A dataset written by :func:`run` as one pyarrow Table (or a polars DataFrame):
    ``table`` 'regions' or 'limit_cycles' (default: the one present), its rows in task order
    (``task_id``; a task's rows as the engine wrote them), whatever the order of the parts
    the threads wrote. The footer metadata (the job, its fingerprint, the engine and schema
    versions) is the table's ``schema.metadata``. Needs pyarrow (``pip install pyarrow``)."""
    try:
        import pyarrow.parquet as pq
        import pyarrow as pa
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise Error("open_dataset needs pyarrow: pip install pyarrow") from e
    root = os.fspath(path)
    tables = [t for t in ("regions", "limit_cycles") if os.path.isdir(os.path.join(root, t))]
    if table is None:
        if not tables:
            raise InputError(f"{root}: no regions/ or limit_cycles/ folder: not a legfeas dataset")
        table = tables[0]
    elif table not in tables:
        raise InputError(f"table: {root} has {tables}, not {table!r}")
    folder = os.path.join(root, table)
    files = sorted(f for f in os.listdir(folder) if f.endswith(".parquet"))
    if not files:
        raise InputError(f"{folder}: no Parquet files yet; run the job first")
    parts = [pq.read_table(os.path.join(folder, f)) for f in files]
    meta = {k: v for k, v in (pq.read_metadata(os.path.join(folder, files[0])).metadata or {}).items()
            if k != b"ARROW:schema"}
    # A stable sort: a task's rows (one chunk, one part) keep their order.
    t = pa.concat_tables(parts).sort_by([("task_id", "ascending")]).replace_schema_metadata(meta)
    if as_polars:
        import polars as pl
        return pl.from_arrow(t)
    return t


def shipped_models() -> List[str]:
    """The names of the models compiled into the engine."""
    return _n.shipped_models()
