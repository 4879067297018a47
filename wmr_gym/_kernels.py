"""Compiled loops for the geometry queries of many robots (optional: ``pip install wmr-gym[fast]``).

With `numba <https://numba.pydata.org>`_ installed, the sonars' ray casts and the body's wall
clearance of N robots run as one compiled loop each (per robot, per ray, per wall) instead of a
few dozen NumPy calls on (N, rays, walls) arrays, whose per-call overhead dominates at the batch
sizes RL uses. Without numba (or with the environment variable ``WMR_GYM_NUMBA=0`` set before
``wmr_gym`` is imported) the NumPy code in :mod:`wmr_gym.world` and :mod:`wmr_gym.sensors` runs
instead; the tests check that both give the same numbers (to rounding: NumPy's vectorised
``sin``/``cos`` may differ from the C library's in the last bit).

The kernels take the padded wall arrays of :class:`wmr_gym.world.WallBatch` and compute exactly
what its NumPy methods compute, in the same operation order: each wall a capsule (a segment with
radius = half the wall thickness, as the pymunk plant's ``Segment`` shapes are), the first
surface a ray meets, the cosine of the incidence there, and ties between walls broken towards
the lower wall index as :func:`numpy.argmin` does. Compiled code is cached on disk
(``cache=True``), so the compile cost (a few seconds) is paid once per installation.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

__all__ = ["NUMBA", "sonar_ranges", "clearance", "raycast", "plant_substep", "read_state"]

NUMBA = False
if os.environ.get("WMR_GYM_NUMBA", "1") != "0":
    try:
        import numba

        NUMBA = True
    except ImportError:  # the NumPy paths serve
        pass


def _njit(fn: Any) -> Any:
    if not NUMBA:
        return fn
    return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)


@_njit
def _ray_capsule(ox, oy, dx, dy, ax, ay, bx, by, ux, uy, length, r):
    """First hit of the unit ray (ox, oy) + t (dx, dy) on the capsule of radius ``r`` around
    the segment a-b (unit direction u, ``length``): (t, cosine of incidence); t = inf if none.
    The cosine is the faces' one when nothing is hit (WallBatch.raycast's convention)."""
    rx, ry = ox - ax, oy - ay
    h = rx * -uy + ry * ux  # signed height of the origin over the segment line
    dn = dx * -uy + dy * ux
    side = 1.0 if h >= 0 else -1.0
    best = math.inf
    cos_inc = -side * dn
    if side * dn < 0:
        t = (side * r - h) / dn  # to the face on the origin's side
        along = rx * ux + ry * uy + t * (dx * ux + dy * uy)
        if t >= 0 and along >= 0 and along <= length:
            best = t
    for cap in range(2):
        if cap == 0:
            cx, cy = rx, ry
        else:
            cx, cy = ox - bx, oy - by
        # end cap: |c + t d|^2 = r^2, smallest root >= 0; there -d.n = -(c.d + t) / r
        bq = cx * dx + cy * dy
        disc = bq * bq - (cx * cx + cy * cy - r * r)
        if disc >= 0:
            t = -bq - math.sqrt(disc)
            if t >= 0 and t < best:
                best = t
                cos_inc = -(bq + t) / r
    return best, cos_inc


@_njit
def _first_hit(ox, oy, dx, dy, w, ax, ay, bx, by, ux, uy, length, valid, radius):
    """(distance, cosine) of the first wall of world ``w`` the ray meets (distance inf: none)."""
    r = radius[w, 0]
    dist, cos_best = math.inf, 0.0
    first = True
    for s in range(ax.shape[1]):
        t, c = _ray_capsule(
            ox,
            oy,
            dx,
            dy,
            ax[w, s],
            ay[w, s],
            bx[w, s],
            by[w, s],
            ux[w, s],
            uy[w, s],
            length[w, s],
            r,
        )
        if not valid[w, s]:
            t = math.inf
        if first or t < dist:  # argmin: the first of equal minima
            dist, cos_best = t, c
            first = False
    return dist, cos_best


@_njit
def raycast(origin, direction, max_range, rows, ax, ay, bx, by, ux, uy, length, valid, radius):
    """:meth:`wmr_gym.world.WallBatch.raycast` for rays (M, R, 2) of the worlds ``rows`` (M,)."""
    m, nr = origin.shape[0], origin.shape[1]
    dist = np.empty((m, nr))
    cos_inc = np.empty((m, nr))
    for j in range(m):
        w = rows[j]
        for k in range(nr):
            d, c = _first_hit(
                origin[j, k, 0],
                origin[j, k, 1],
                direction[j, k, 0],
                direction[j, k, 1],
                w,
                ax,
                ay,
                bx,
                by,
                ux,
                uy,
                length,
                valid,
                radius,
            )
            dist[j, k] = d if d <= max_range[k] else math.inf
            cos_inc[j, k] = c
    return dist, cos_inc


@_njit
def sonar_ranges(
    poses,
    rows,
    mx,
    my,
    angle,
    ray_max,
    cos_min,
    bounds,
    max_range,
    ax,
    ay,
    bx,
    by,
    ux,
    uy,
    length,
    valid,
    radius,
):
    """:meth:`wmr_gym.sensors.SonarBatch.true_ranges` fused with the ray casts: noise-free
    ranges (M, K) and echo points (M, K, 2) of the robots at ``poses`` (M, 3) in the worlds
    ``rows``; sonar k owns the rays ``bounds[k]:bounds[k + 1]``."""
    m, nk = poses.shape[0], bounds.shape[0] - 1
    ranges = np.empty((m, nk))
    echo = np.full((m, nk, 2), np.nan)
    for j in range(m):
        x, y, th = poses[j, 0], poses[j, 1], poses[j, 2]
        c, s = math.cos(th), math.sin(th)
        w = rows[j]
        for k in range(nk):
            best, bx_, by_ = math.inf, 0.0, 0.0
            for q in range(bounds[k], bounds[k + 1]):
                ox = x + c * mx[q] - s * my[q]
                oy = y + s * mx[q] + c * my[q]
                a = th + angle[q]
                dx, dy = math.cos(a), math.sin(a)
                d, ci = _first_hit(ox, oy, dx, dy, w, ax, ay, bx, by, ux, uy, length, valid, radius)
                if d > ray_max[q] or ci < cos_min[q]:  # out of range, or too oblique
                    continue
                if d < best:
                    best, bx_, by_ = d, ox + d * dx, oy + d * dy
            if best < math.inf:
                ranges[j, k] = best
                echo[j, k, 0], echo[j, k, 1] = bx_, by_
            else:
                ranges[j, k] = max_range[k]
    return ranges, echo


@_njit
def clearance(points, max_d, rows, ax, ay, ux, uy, length, valid, radius):
    """:meth:`wmr_gym.world.WallBatch.clearance`: the smallest gap (M,) between the points
    (M, P, 2) and the walls of the worlds ``rows``, in [0, max_d]."""
    m, npts = points.shape[0], points.shape[1]
    out = np.empty(m)
    for j in range(m):
        w = rows[j]
        r = radius[w, 0]
        gap = math.inf
        for p in range(npts):
            px, py = points[j, p, 0], points[j, p, 1]
            for s in range(ax.shape[1]):
                if not valid[w, s]:
                    continue
                rx, ry = px - ax[w, s], py - ay[w, s]
                t = rx * ux[w, s] + ry * uy[w, s]
                t = min(max(t, 0.0), length[w, s])
                ex, ey = rx - t * ux[w, s], ry - t * uy[w, s]
                g = math.sqrt(ex * ex + ey * ey) - r
                if g < gap:
                    gap = g
        out[j] = min(max(gap, 0.0), max_d)
    return out


# --- the plant's physics sub-step, compiled from its own source -------------------------------
_SUBSTEP: Any = None

_HEADER = '''"""Generated by wmr_gym._kernels.plant_substep from the sources of wmr_gym.plant._substep
and wmr_gym.dynamics (key {key}); numba caches its compiled code next to it. Safe to delete."""

from __future__ import annotations

from collections import namedtuple

import numba
import numpy as np

from wmr_gym import _numba_xp as xp
from wmr_gym.dynamics import ContactSolution, DynamicsWeights, _Null, _State
from wmr_gym.scalar import ScalarMath

params_type = namedtuple("params_type", {names!r})
model_type = namedtuple("model_type", ("params", "weights", "radius_right_m", "radius_left_m"))
'''

_FOOTER = """

@numba.njit(cache=True)
def forward_prepared(params, weights, r1, r2, v, w, tau_right, tau_left):
    st = _state(params, v, w, r1, r2)
    nl = _null(params, st, r1, r2, weights)
    return _forward_scalar(params, st, nl, v, w, tau_right, tau_left, r1, r2, weights)


@numba.njit(cache=True)
def row(P, i):
    return params_type({fields})


@numba.njit(cache=True)
def one(p_row, weights, r1, r2, th, vx, vy, w, tau1, tau2, dt, out, first):
    model = model_type(row(p_row, 0), weights, r1, r2)
    if first:  # a new hold: the accelerations at the start predict the middle
        vxn, vyn, wn, d1, d2, skid, lat, sol, trac, _, acc = _substep(
            0, model, th, vx, vy, w, tau1, tau2, dt
        )
    else:  # within a hold: the previous sub-step's, kept in out[13:15]
        vxn, vyn, wn, d1, d2, skid, lat, sol, trac, _, acc = _substep(
            0, model, th, vx, vy, w, tau1, tau2, dt, None, (out[13], out[14])
        )
    out[0], out[1], out[2], out[3], out[4] = vxn, vyn, wn, d1, d2
    out[5], out[6] = 1.0 if skid else 0.0, lat
    out[7], out[8], out[9], out[10] = sol.n_right, sol.n_left, sol.n_front, sol.n_rear
    out[11] = 1.0 if trac else 0.0
    out[12] = min(sol.n_front, sol.n_rear)
    out[13], out[14] = acc


@numba.njit(cache=True)
def run(P, wts, r1, r2, pose, vel, w, tau1, tau2, dt, out, fx, first):
    weights = DynamicsWeights(wts[0], wts[1])
    mass, inertia, rec, inverse, cols, wheel_angle, skid_any, lift_any = fx
    vc, wc, fc, tc = cols[0], cols[1], cols[2], cols[3]
    for i in range(pose.shape[0]):
        vx, vy, wi = vel[i, 0], vel[i, 1], w[i]
        o = out[i]
        th = pose[i, 2]
        one(P[i : i + 1], weights, r1[i], r2[i], th, vx, vy, wi, tau1[i], tau2[i], dt, o, first)
        wheel_angle[i, 0] += o[3]
        wheel_angle[i, 1] += o[4]
        skid_any[i] |= o[5] > 0.0
        lift_any[i] |= o[12] < 0.0
        # the body's record: the mean velocity Chipmunk moves it with, and the force and
        # torque that take it to the end velocity (BatchPlant._step_batched)
        k = inverse[i]
        rec[k, vc] = 0.5 * (vx + o[0])
        rec[k, vc + 1] = 0.5 * (vy + o[1])
        rec[k, wc] = 0.5 * (wi + o[2])
        rec[k, fc] = mass[i] * (o[0] - vx) / (2.0 * dt)
        rec[k, fc + 1] = mass[i] * (o[1] - vy) / (2.0 * dt)
        rec[k, tc] = inertia[i] * (o[2] - wi) / (2.0 * dt)


@numba.njit(cache=True)
def run_one(p_row, wts, r1, r2, th, vx, vy, w, tau1, tau2, dt, out, first):
    weights = DynamicsWeights(wts[0], wts[1])
    one(p_row, weights, r1, r2, th, vx, vy, w, tau1, tau2, dt, out, first)
"""


#: functions the generated module defines itself instead of copying (type dispatch, NumPy)
_NOT_COPIED = frozenset({"forward_prepared", "_lib", "_prep"})


def _copied_functions() -> list[Any]:
    """:func:`wmr_gym.plant._substep`, the scalar forward dynamics, and every function of the
    plant and the dynamics they call, directly or not (callees first)."""
    import inspect
    import types

    from . import dynamics, plant

    modules = {plant.__name__, dynamics.__name__}
    order: list[Any] = []

    def names(code: types.CodeType) -> set[str]:
        out = set(code.co_names)
        for c in code.co_consts:  # nested functions (closures) use names too
            if isinstance(c, types.CodeType):
                out |= names(c)
        return out

    def visit(fn: Any) -> None:
        for name in sorted(names(fn.__code__)):
            g = fn.__globals__.get(name)
            if (
                inspect.isfunction(g)
                and g.__module__ in modules
                and name not in _NOT_COPIED
                and g not in order
            ):
                visit(g)
        if fn not in order:
            order.append(fn)

    # the generated forward_prepared calls these three (the scalar branch of the original)
    for root in (dynamics._state, dynamics._null, dynamics._forward_scalar, plant._substep):
        visit(root)
    return order


def kernel_source() -> str:
    """The generated module's text: :func:`wmr_gym.plant._substep` and the functions of the
    plant and the dynamics it calls (:func:`_copied_functions`), copied from their *current*
    source with ``xp`` made a module of compiled plain-float functions
    (:mod:`wmr_gym._numba_xp`) instead of an argument or ``_lib(...)`` (the ``xp`` parameter
    is kept as an unused ``_xp``, and callers pass ``0`` for it), then the loops over robots.
    No second copy of the dynamics is kept in the repository."""
    import inspect
    import re
    import textwrap

    from . import plant

    parts = []
    for fn in _copied_functions():
        src = textwrap.dedent(inspect.getsource(fn))
        src = re.sub(r"^[ \t]*xp = _lib\([^)]*\)\n", "", src, flags=re.M)
        src = re.sub(r"^def (\w+)\(xp, ", r"def \1(_xp, ", src, flags=re.M)
        src = src.replace("(xp, ", "(0, ")
        if "_lib(" in src or (fn is plant._substep and not src.startswith("def _substep(_xp, ")):
            raise RuntimeError(
                f"wmr_gym._kernels: cannot compile {fn.__qualname__} from its source (update "
                "_kernels.kernel_source, or run without numba: WMR_GYM_NUMBA=0)"
            )
        parts.append("@numba.njit(cache=True)\n" + src)
    names = plant.ParamsBatch.NAMES
    fields = ", ".join(f"P[i, {k}]" for k in range(len(names)))
    body = "\n\n".join(parts)
    text = _HEADER + "\n\n" + body + _FOOTER.format(fields=fields)
    return text.replace("{names!r}", repr(names))


def _cache_root() -> Any:
    from pathlib import Path

    env = os.environ.get("WMR_GYM_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "wmr_gym"


def _generated_module() -> Any:
    """The kernel module (:func:`kernel_source`), written to a folder named by a hash of its
    text, of :mod:`wmr_gym._numba_xp` and of numba's version: numba caches the compiled code
    next to it, so later processes load it instead of compiling (seconds), and any edit of the
    sources it copies or calls makes a new folder rather than reusing stale code."""
    import hashlib
    import importlib.util
    import inspect
    import sys
    import tempfile
    from pathlib import Path

    from . import _numba_xp

    body = kernel_source()
    # the key covers what the compiled code depends on: the generated text, the compiled
    # plain-float functions it calls (xp), and numba
    deps = numba.__version__ + inspect.getsource(_numba_xp) + body
    key = hashlib.sha256(deps.encode()).hexdigest()[:16]
    text = body.replace("(key {key})", f"(key {key})")
    name = f"wmr_gym_plant_kernel_{key}"
    if name in sys.modules:
        return sys.modules[name]
    roots = [_cache_root(), Path(tempfile.gettempdir()) / f"wmr_gym-{os.getuid()}"]
    for root in roots:
        folder = root / key
        path = folder / "plant_kernel.py"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            if not path.exists() or path.read_text() != text:
                tmp = folder / f".plant_kernel.{os.getpid()}.tmp"
                tmp.write_text(text)
                os.replace(tmp, path)  # atomic: a concurrent process sees all or nothing
            break
        except OSError:
            continue
    else:
        raise RuntimeError(f"wmr_gym: no writable folder for the compiled kernels in {roots}")
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def plant_substep() -> Any:
    """The compiled sub-step of N robots (numba), loaded (or compiled) on first use.

    Returns ``(f, f_one)``: ``f(P, weights, r1, r2, pose, vel, w, tau1, tau2, dt, out, fx,
    first)``
    with ``P`` (N, K) the robots' parameters, columns in
    :attr:`wmr_gym.plant.ParamsBatch.NAMES` order, the radii, torques and yaw rates (N,),
    ``pose`` (N, 3), world velocities ``vel`` (N, 2), ``weights`` (2,), ``fx`` the plant's
    ``(mass, inertia, body records, record of robot i, columns (vx, w, Fx, torque), wheel
    angles (N, 2), skid flags, castor-lift flags)``, updated in place (wheel angles advanced,
    flags or-ed, each body's mean velocity and its force written), and ``out`` (N, 15)
    receiving per robot the end-of-sub-step ``vx', vy', w',
    dphi1, dphi2, skid, lat, n_right, n_left, n_front, n_rear, traction`` (flags as 0/1),
    ``min(n_front, n_rear)`` and the sub-step's accelerations ``v', w'``; ``first``: the first
    sub-step of a torque hold (else ``out`` holds the previous sub-step's, whose accelerations
    predict this one's middle); ``f_one`` the same for one robot, with ``P`` (1, K), plain
    floats and ``out`` (15,). Each robot runs :func:`wmr_gym.plant._substep` over
    :func:`wmr_gym.dynamics._forward_scalar`: the functions the single robot runs in Python,
    compiled from their source (:func:`kernel_source`). Cached on disk in
    ``WMR_GYM_CACHE_DIR`` (default ``~/.cache/wmr_gym``).
    """
    global _SUBSTEP
    if _SUBSTEP is None:
        if not NUMBA:
            raise RuntimeError("plant_substep needs numba (pip install wmr-gym[fast])")
        module = _generated_module()
        _SUBSTEP = (module.run, module.run_one)
    return _SUBSTEP


@_njit
def read_state(rec, inverse, cols, origin, pose, vel, w, v):
    """:meth:`wmr_gym.plant.BatchPlant._read_state` from pymunk's batch records ``rec``
    (bodies, stride): robot i's record ``inverse[i]``, columns ``cols`` = x, y, angle, vx, vy,
    w. Writes ``pose`` (N, 3, world frames), ``vel`` (N, 2), ``w`` and the body-frame ``v``
    (N,) along the heading."""
    for i in range(pose.shape[0]):
        k = inverse[i]
        th, wi = rec[k, cols[2]], rec[k, cols[5]]
        vx, vy = rec[k, cols[3]], rec[k, cols[4]]
        pose[i, 0] = rec[k, cols[0]] - origin[i, 0]
        pose[i, 1] = rec[k, cols[1]] - origin[i, 1]
        pose[i, 2] = th
        vel[i, 0], vel[i, 1], w[i] = vx, vy, wi
        v[i] = vx * math.cos(th) + vy * math.sin(th)
