"""Issue 12: the physics stays valid or is refused (walls hold at full torque, unstable steps
are refused), every option is validated with an error naming it, and clones made during a wall
contact continue exactly like the original."""

from __future__ import annotations

import copy
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wmr_gym  # noqa: F401  (registers the ids)
from wmr_gym.params import THESIS_PARAMS as P
from wmr_gym.plant import BatchPlant, reachable_rates, top_speed_m_per_s
from wmr_gym.world import WallBatch, World, room

MAX_PENETRATION_M = 0.02


# --- independent geometry: how deep each robot's body is in a wall, and is it in its room ----
def penetration_m(plant: BatchPlant, walls: WallBatch) -> np.ndarray:
    """Depth (m, >= 0) to which each robot's body box reaches into its walls (capsules of the
    walls' half-thickness around their segments): the walls' radius less the smallest signed
    distance from a segment to the box, found by golden-section search along each segment (the
    signed distance to a box is convex, so along a segment it has one minimum)."""
    x, y, th = (plant.pose[:, k, None] for k in range(3))
    c, s = np.cos(th), np.sin(th)
    hx, hy = plant.params.half_length_m[:, None], plant.params.half_track_m[:, None]

    def sd(t):  # signed distance (N, S) of the point at t along each wall to its robot's box
        px = walls.a[..., 0] + t * (walls.b[..., 0] - walls.a[..., 0]) - x
        py = walls.a[..., 1] + t * (walls.b[..., 1] - walls.a[..., 1]) - y
        qx, qy = np.abs(c * px + s * py) - hx, np.abs(-s * px + c * py) - hy
        return np.hypot(np.maximum(qx, 0), np.maximum(qy, 0)) + np.minimum(np.maximum(qx, qy), 0)

    g = (math.sqrt(5) - 1) / 2
    lo, hi = np.zeros(walls.valid.shape), np.ones(walls.valid.shape)
    m1, m2 = hi - g, lo + g
    f1, f2 = sd(m1), sd(m2)
    for _ in range(32):  # the bracket shrinks to 0.618^32 = 2e-7 of the wall's length
        left = f1 < f2
        hi, lo = np.where(left, m2, hi), np.where(left, lo, m1)
        m_new = np.where(left, hi - g * (hi - lo), lo + g * (hi - lo))
        f_new = sd(m_new)
        m1, m2 = np.where(left, m_new, m2), np.where(left, m1, m_new)
        f1, f2 = np.where(left, f_new, f2), np.where(left, f1, f_new)
    best = np.minimum(np.minimum(f1, f2), np.minimum(sd(lo * 0.0), sd(lo * 0.0 + 1.0)))
    best = np.where(walls.valid, best, np.inf)
    return np.maximum(walls.radius[:, 0] - best.min(axis=1), 0.0)


def inside_rooms(walls: WallBatch, xy: np.ndarray) -> np.ndarray:
    """Whether each robot's centre (N, 2) is inside its world's walls, a closed polygon whose
    edges are the walls in order (even-odd rule, all robots at once)."""
    x, y = xy[:, 0:1], xy[:, 1:2]
    (x1, y1), (x2, y2) = np.moveaxis(walls.a, -1, 0), np.moveaxis(walls.b, -1, 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = ((y1 > y) != (y2 > y)) & (x < x1 + (y - y1) * (x2 - x1) / (y2 - y1))
    return (np.sum(cross & walls.valid, axis=1) % 2) == 1


def watch_substeps(sim, record) -> None:
    """Check the bodies after every physics sub-step (the plant's own step, then a read)."""
    plant = sim.plant
    step = plant._space_step

    def checked(dt):
        step(dt)
        plant._read_state()
        record(plant)

    plant._space_step = checked


def test_no_speed_gain_while_skidding_in_a_turn():
    """From rest, torques (30, 20) N m: the robot skids round a circle. Before the skid fix in
    plant._substep it passed its top speed within 2 s and reached 1,081 m/s within 30 s."""
    plant = BatchPlant(1, P, 0.01)
    plant.place(0, P, None, (0.0, 0.0, 0.0))
    fastest = 0.0
    for _ in range(300):
        plant.step(30.0, 20.0, 1)
        fastest = max(fastest, float(np.hypot(*plant.velocity_world[0])))
    assert fastest <= top_speed_m_per_s(P) * 1.01, fastest


# --- item 3: walls hold ----------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ["WMRWallFollow-v2", "WMRPointToPoseGoal-v1"])
def test_full_torque_into_walls_never_sinks_nor_leaves_the_room(env_id):
    """64 sub-envs x 400 control steps of bang-bang full torque per id (51,200 steps in all, at
    the default rates): wall following ends an episode at each crash; the goal task keeps
    driving into and along the walls. After every physics sub-step, every body is in its room
    and no deeper than 2 cm in a wall."""
    n, steps = 64, 400
    env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
    sim = env.unwrapped.sim
    worst = {"depth": 0.0, "outside": 0, "contacts": 0}

    def record(plant):
        worst["depth"] = max(worst["depth"], float(penetration_m(plant, sim.walls).max()))
        worst["contacts"] += int(plant.in_contact.sum())
        worst["outside"] += int((~inside_rooms(sim.walls, plant.pose[:, :2])).sum())

    watch_substeps(sim, record)
    env.reset(seed=7)
    rng = np.random.default_rng(0)
    action = np.ones((n, 2))
    for _ in range(steps):
        change = rng.random(n) < 0.1  # hold each bang-bang command ~10 steps
        action[change] = rng.choice([-1.0, 1.0], size=(int(change.sum()), 2), p=[0.3, 0.7])
        env.step(action.astype(np.float32))
    assert worst["contacts"] > 100  # the robots did drive into walls
    assert worst["outside"] == 0
    assert worst["depth"] <= MAX_PENETRATION_M, worst


def test_crashes_at_top_speed_and_spinning_stay_out_of_the_walls():
    """Robots placed at their top speed (33.15 m/s) heading into a wall at angles from head-on
    to grazing, some spinning at full differential torque: never deeper than 2 cm, never out."""
    rng = np.random.default_rng(3)
    n = 48
    plant = BatchPlant(n, P, 0.01)
    walls = WallBatch(n)
    worlds = []
    for i in range(n):
        w = room(12.0, 10.0)
        incidence = rng.uniform(0.0, math.radians(80.0))
        plant.place(i, P, w, (6.0, 5.0, incidence + rng.choice([0, math.pi])), 33.15)
        walls.set(i, w)
        worlds.append(w)
    tau = np.where(rng.random((n, 2)) < 0.7, 30.0, -30.0)
    tau[: n // 3] = [30.0, 30.0]  # straight on
    deepest = 0.0
    for _ in range(400):
        plant.step(tau[:, 0], tau[:, 1], 1)
        deepest = max(deepest, float(penetration_m(plant, walls).max()))
        assert inside_rooms(walls, plant.pose[:, :2]).all()
    assert deepest <= MAX_PENETRATION_M


def test_an_overlap_is_undone_at_the_end_of_the_step():
    """One robot at 33 m/s 0.1 m from a wall: Chipmunk's step carries it 0.23 m into the wall;
    at the end of that step it is back out to the 5 mm slop, and it stays there."""
    plant = BatchPlant(2, P, 0.01)
    for i in range(2):
        plant.place(i, P, room(12.0, 10.0), (12.0 - 0.1 - 0.8 - 0.1, 5.0, 0.0), 33.0)
    walls = WallBatch(2)
    for i in range(2):
        walls.set(i, room(12.0, 10.0))
    plant.step(30.0, 30.0, 1)
    assert plant.in_contact.all()
    assert np.all(penetration_m(plant, walls) <= 0.005 + 1e-9)
    for _ in range(50):
        plant.step(30.0, 30.0, 1)
    assert np.all(penetration_m(plant, walls) <= 0.005 + 1e-9)
    assert np.all(np.abs(plant.v_m_per_s) < 0.1)  # pushing, not moving


@pytest.mark.parametrize("dt", [0.025, 0.05, 0.1, 0.5, 1.0])
def test_a_physics_step_the_contact_solver_cannot_resolve_is_refused(dt):
    with pytest.raises(ValueError, match=r"physics_dt.*through the wall.*physics_dt <= 0\.013"):
        gym.make("WMRWallFollow-v2", physics_dt=dt, control_dt=dt)


def test_the_step_limit_follows_the_robot_the_options_allow():
    gym.make("WMRPointToPose-v2", physics_dt=0.0125)  # 0.42 m per step at 33.3 m/s: fine
    gym.make("WMRPointToPose-v2", physics_dt=0.025, torque_limit_nm=10.0)  # 11 m/s
    with pytest.raises(ValueError, match="physics_dt.*333 m/s"):
        gym.make("WMRPointToPose-v2", domain_randomization={"friction": 0.9})
    with pytest.raises(ValueError, match="viscous_friction_kg_per_s"):
        gym.make("WMRPointToPose-v2", params=P.replace(viscous_friction_kg_per_s=0.0))
    thin = World(walls=room().walls, wall_thickness_m=0.01, name="thin")
    plant = BatchPlant(1, P, 0.0125)  # fine for the tasks' 0.2 m walls, not for 1 cm ones
    with pytest.raises(ValueError, match="'thin'.*physics_dt <= 0.01"):
        plant.place(0, P, thin, (6.0, 5.0, 0.0))


def test_top_speed_and_reachable_rates_against_the_plant():
    """Closed form 2 beta tau / (R xi_v) above what the plant reaches (33.15 m/s straight,
    41.44 rad/s spinning: Coulomb and rolling friction take the rest), and the energy bound
    on the yaw rate above both."""
    v_top = top_speed_m_per_s(P)
    assert v_top == pytest.approx(2 * 4 * 30 / (0.18 * 40))
    plant = BatchPlant(2, P, 0.01)
    for i in range(2):
        plant.place(i, P, None, (0.0, 0.0, 0.0))
    for _ in range(400):
        plant.step(np.array([30.0, 30.0]), np.array([30.0, -30.0]), 5)
    v, w = plant.v_m_per_s[0], plant.w_rad_per_s[1]
    assert 33.0 < v < v_top and 41.3 < w < v_top / P.half_track_m
    v_b, w_b = reachable_rates(P, v_top)
    assert v_b == pytest.approx(v_top) and w_b > v_top / P.half_track_m


def test_observation_rate_bounds_hold_for_the_options_or_are_refused():
    for env_id in ("WMRWallFollow-v2", "WMRPointToPose-v2"):
        lay = gym.make(env_id).unwrapped.observation_layout
        for name in ("speed", "yaw_rate"):
            assert lay.high[lay[name]] == 100.0 and lay.low[lay[name]] == -100.0
    gym.make("WMRPointToPose-v2", domain_randomization=True)
    with pytest.raises(ValueError, match="yaw_rate reading of 1"):
        gym.make("WMRPointToPose-v2", domain_randomization={"friction": 0.5}, physics_dt=0.005)


# --- item 9: clones in contact ----------------------------------------------------------------
def _drive_until_contact(env, seed, action):
    env.reset(seed=seed)
    for _ in range(400):
        info = env.step(action)[4]
        if info["collision"]:
            return True
    return False


@pytest.mark.parametrize("env_id", ["WMRWallFollow-v2", "WMRPointToPoseGoal-v1"])
@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_clone_made_in_contact_continues_exactly(env_id, how):
    clone = copy.deepcopy if how == "deepcopy" else (lambda e: pickle.loads(pickle.dumps(e)))
    rng = np.random.default_rng(1)
    clones = 0
    for seed in range(6):
        env = gym.make(env_id).unwrapped
        push = np.array([1.0, 0.9])  # a wide curve: every seed's robot reaches a wall
        if not _drive_until_contact(env, seed, push):
            continue
        for _ in range(4):  # clone at successive steps of the contact
            twin = clone(env)
            clones += 1
            for _ in range(5):
                a = np.clip(push + rng.normal(0, 0.3, 2), -1, 1)
                one, two = env.step(a), twin.step(a)
                for x, y in zip(one, two, strict=True):
                    if isinstance(x, dict) and "pose" in x:
                        np.testing.assert_array_equal(x["pose"], y["pose"])
                        assert x["collision"] == y["collision"]
                    elif isinstance(x, dict):  # Dict observation
                        for k in x:
                            np.testing.assert_array_equal(x[k], y[k])
                    else:
                        np.testing.assert_array_equal(x, y)
            env.step(push)
    assert clones >= 16


def test_a_vector_env_pickled_in_contact_continues_exactly():
    n = 8
    env = gym.make_vec("WMRPointToPoseGoal-v1", num_envs=n, vectorization_mode="vector_entry_point")
    env.reset(seed=3)
    push = np.tile([1.0, 0.7], (n, 1)).astype(np.float32)
    touching = 0
    for _ in range(200):
        info = env.step(push)[4]
        touching = max(touching, int(info["collision"].sum()))
        if touching >= 2:
            break
    assert touching >= 2
    twin = pickle.loads(pickle.dumps(env))
    for _ in range(20):
        a, b = env.step(push), twin.step(push)
        for k in a[0]:
            np.testing.assert_array_equal(a[0][k], b[0][k])
        np.testing.assert_array_equal(a[1], b[1])
        np.testing.assert_array_equal(a[4]["pose"], b[4]["pose"])


# --- item 4: every option validated, every error names it -----------------------------------
@pytest.mark.parametrize(
    "kwargs,named",
    [
        ({"sonar": {"n_rays": 2.5}}, r"sonar\['n_rays'\]"),
        ({"sonar": {"n_rays": 0}}, r"sonar\['n_rays'\]"),
        ({"sonar": {"n_rays": 10**6}}, r"sonar\['n_rays'\]"),
        ({"sonar": {"n_rays": True}}, r"sonar\['n_rays'\]"),
        ({"sonar": {"max_incidence_rad": math.nan}}, "max_incidence_rad"),
        ({"sonar": {"max_incidence_rad": -1.0}}, "max_incidence_rad"),
        ({"sonar": {"max_incidence_rad": 100.0}}, "max_incidence_rad"),
        ({"sonar": {"noise_std_m": math.inf}}, "noise_std_m"),
        ({"sonar": {"update_period_s": math.inf}}, "update_period_s"),
        ({"sonar": {"max_range_m": 9.0}}, "max_range_m"),
        ({"sonar": {"min_range_m": 5.0, "max_range_m": 4.0}}, "min_range_m < max_range_m"),
        ({"sonar": [1, 2]}, "sonar"),
        ({"torque_limit_nm": True}, "torque_limit_nm"),
        ({"load_mass_kg": "20"}, "load_mass_kg"),
        ({"load_mass_kg": 1 + 2j}, "load_mass_kg"),
        ({"sensor_noise": np.array([1.0])}, "sensor_noise"),
        ({"encoder_counts_per_rev": 2048.5}, "encoder_counts_per_rev"),
        ({"params": "thesis"}, "params"),
        ({"params": {"body_mass_kg": 100}}, "params"),
        ({"reference_distance_m": "1.5"}, "reference_distance_m"),
        ({"domain_randomization": {"mass": True}}, "mass"),
    ],
)
def test_bad_make_options_are_value_errors_naming_them(kwargs, named):
    with pytest.raises(ValueError, match=named):
        gym.make("WMRWallFollow-v2", **kwargs)


@pytest.mark.parametrize(
    "env_id,options,named",
    [
        ("WMRWallFollow-v2", {"start_pose": (1e6, 0.0, 0.0)}, "start_pose.*outside"),
        ("WMRWallFollow-v2", {"start_pose": (0.5, 0.5, 0.0)}, "start_pose.*into the wall"),
        ("WMRWallFollow-v2", {"case": "thesis_1", "start_pose": (-3, 0, 0)}, "behind the wall"),
        ("WMRWallFollow-v2", {"case": "thesis_1", "start_pose": (-0.5, 0, 0)}, "into the wall"),
        ("WMRWallFollow-v2", {"start_pose": "abc"}, "start_pose"),
        ("WMRWallFollow-v2", {"start_pose": [[1, 2, 3]]}, "start_pose"),
        ("WMRWallFollow-v2", {"start_pose": (1.0, True, 0.0)}, "start_pose"),
        ("WMRWallFollow-v2", {"case": ["thesis_1"]}, "case"),
        ("WMRWallFollow-v2", {"reference_distance_m": math.nan}, "reference_distance_m"),
        ("WMRPointToPose-v2", {"goal_pose": (14.0, 14.0, 0.7)}, "goal_pose.*into the wall"),
        ("WMRPointToPose-v2", {"start_pose": (20.0, 0.0, 0.0)}, "start_pose"),
    ],
)
def test_bad_reset_options_are_value_errors_naming_them(env_id, options, named):
    env = gym.make(env_id)
    with pytest.raises(ValueError, match=named):
        env.reset(seed=0, options=options)


def test_good_poses_are_accepted():
    gym.make("WMRWallFollow-v2").reset(
        seed=0, options={"case": "thesis_1", "start_pose": (1.5, 0, 0)}
    )
    gym.make("WMRPointToPose-v2").reset(seed=0, options={"goal_pose": (14.0, 14.0, 0.0)})


@pytest.mark.parametrize(
    "action",
    [
        np.array([0.5 + 1j, 0.0]),
        np.array(["0.5", "0.1"]),
        np.ma.masked_array([0.5, 0.1], mask=[True, False]),
        np.zeros((1, 2)),
        np.zeros((2, 1)),
        np.array([True, False]),
        [0.1, None],
        0.5,
    ],
)
def test_one_rule_for_actions(action):
    env = gym.make("WMRPointToPose-v2")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)


# --- property-based: every draw is an error naming the option or a sane env -----------------
_number = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(-(10**6), 10**6),
    st.booleans(),
    st.text(max_size=3),
    st.none(),
)
_MAKE = {
    "load_mass_kg": st.one_of(st.floats(0, 40), _number),
    "torque_limit_nm": st.one_of(st.floats(1, 30), _number),
    "wheel_radius_mismatch": st.one_of(st.floats(-0.2, 0.2), _number),
    "sensor_noise": st.one_of(st.floats(0, 10), _number),
    "encoder_counts_per_rev": st.one_of(st.integers(1, 5000), _number),
    "command_latency_steps": st.one_of(st.integers(0, 5), _number),
    "domain_randomization": st.one_of(
        st.booleans(),
        st.none(),
        st.dictionaries(
            st.sampled_from(["mass", "inertia", "friction", "wheel_radius", "gravity"]),
            st.one_of(st.floats(0, 0.3), _number),
            max_size=3,
        ),
    ),
    "physics_dt": st.one_of(st.sampled_from([0.005, 0.01, 0.0125, 0.025]), _number),
}
_SONAR = st.dictionaries(
    st.sampled_from(
        [
            "n_rays",
            "max_incidence_rad",
            "noise_std_m",
            "update_period_s",
            "max_range_m",
            "min_range_m",
            "cone_half_angle_rad",
            "dropout_prob",
            "colour",
        ]
    ),
    st.one_of(st.integers(0, 100), st.floats(-1, 10), _number),
    max_size=3,
)


def _sane_or_named(make, names):
    """Build with ``make``; a ValueError must name one of ``names`` (the options drawn)."""
    try:
        return make()
    except ValueError as e:
        assert any(n in str(e) for n in names), f"{e} names none of {names}"
        return None


def _hundred_steps_in_bounds(env, rng):
    space = env.observation_space
    obs, _ = env.reset(seed=int(rng.integers(1000)))
    for _ in range(100):
        obs, r, term, trunc, _ = env.step(rng.uniform(-1.2, 1.2, 2).astype(np.float32))
        parts = obs.values() if isinstance(obs, dict) else [obs]
        assert all(np.all(np.isfinite(p)) for p in parts) and math.isfinite(r)
        assert space.contains(obs), obs
        if term or trunc:
            env.reset()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    env_id=st.sampled_from(["WMRWallFollow-v2", "WMRPointToPose-v2", "WMRPointToPoseGoal-v1"]),
    options=st.fixed_dictionaries({}, optional=_MAKE),
    sonar=st.one_of(st.none(), _SONAR),
    seed=st.integers(0, 2**16),
)
def test_make_options_property(env_id, options, sonar, seed):
    kw = dict(options)
    if sonar is not None and env_id == "WMRWallFollow-v2":
        kw["sonar"] = sonar
    if "physics_dt" in kw:
        kw["control_dt"] = 0.05
    names = list(kw) + ["control_dt", "params / torque_limit_nm"]
    env = _sane_or_named(lambda: gym.make(env_id, **kw), names)
    if env is not None:
        _hundred_steps_in_bounds(env, np.random.default_rng(seed))


_POSE = st.one_of(
    st.tuples(st.floats(-30, 30), st.floats(-30, 30), st.floats(-7, 7)),
    st.tuples(_number, _number, _number),
    st.lists(st.floats(-5, 5), max_size=4),
    _number,
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    env_id=st.sampled_from(["WMRWallFollow-v2", "WMRPointToPose-v2"]),
    options=st.fixed_dictionaries(
        {},
        optional={
            "case": st.one_of(st.sampled_from(["thesis", "thesis_1", "thesis_load"]), _number),
            "start_pose": _POSE,
            "goal_pose": _POSE,
            "reference_distance_m": st.one_of(st.floats(0.5, 6), _number),
        },
    ),
    seed=st.integers(0, 2**16),
)
def test_reset_options_property(env_id, options, seed):
    env = gym.make(env_id)
    rng = np.random.default_rng(seed)
    try:
        env.reset(seed=seed, options=options)
    except ValueError as e:
        assert any(n in str(e) for n in options), f"{e} names none of {list(options)}"
        return
    _hundred_steps_in_bounds(env, rng)


@settings(max_examples=60, deadline=None)
@given(
    action=st.one_of(
        st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=3),
        st.tuples(_number, _number),
        st.lists(st.lists(st.floats(-2, 2), min_size=2, max_size=2), min_size=1, max_size=2),
        _number,
        st.lists(st.complex_numbers(max_magnitude=2), min_size=2, max_size=2),
    )
)
def test_actions_property(action):
    """Anything is either a ValueError about the action or a step with sane observations."""
    env = gym.make("WMRWallFollow-v2")
    env.reset(seed=0)
    try:
        obs = env.step(action)[0]
    except ValueError as e:
        assert "action" in str(e)
        return
    a = np.asarray(action, dtype=float)
    assert a.shape == (2,) and np.all(np.isfinite(a))
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
