import math, numpy as np
from wmr_gym.tasks.point_to_pose import PointToPoseTask, wrap_angle
from wmr_gym.tasks.base import StepResult

class P2PB(PointToPoseTask):
    """Stronger near-goal shaping: heading, speed and yaw rate within NEAR m, success bigger."""
    NEAR = 1.0; CH = 1.0; CV = 0.5; CW = 0.2
    REWARD_WEIGHTS = {"approach": 1.0, "torque": 0.05, "time": 1.0, "collision": 10.0, "success": 20.0}

    def potential(self, d, eth, v, xp=np, w=0.0):
        near = xp.clip(1.0 - d / self.NEAR, 0.0, 1.0)
        return -(d + near * (self.CH * abs(eth) + self.CV * abs(v) + self.CW * abs(w)))

    def begin(self, i, episode, sim):
        self.goal[i] = episode.data["goal"]; self.case[i] = episode.data["case"]
        d, eth = self.errors(sim)
        v = sim.plant.v_m_per_s[sim.r]; w = sim.plant.w_rad_per_s[sim.r]
        self.phi_prev[i] = sim.row(self.potential(d, eth, v, sim.xp, w), i)

    def evaluate(self, sim):
        xp, r = sim.xp, sim.r
        dt = sim.config.control_dt
        wt = self.reward_weights
        d, eth = self.errors(sim)
        plant = sim.plant
        v, w = plant.v_m_per_s[r], plant.w_rad_per_s[r]
        a0, a1 = sim.last_action[r, 0], sim.last_action[r, 1]
        phi = self.potential(d, eth, v, xp, w)
        contact = plant.in_contact[r]
        success = ((d < self.position_tolerance_m) & (abs(eth) < self.heading_tolerance_rad)
                   & (abs(v) < 0.1) & (abs(w) < 0.2) & ~contact)
        terms = {
            "approach": wt["approach"] * (phi - self.phi_prev[r]),
            "torque": -wt["torque"] * ((a0 * a0 + a1 * a1) / 2) * dt,
            "time": xp.full(self.n, -wt["time"] * dt),
            "collision": xp.where(contact, -wt["collision"], 0.0),
            "success": xp.where(success, wt["success"], 0.0),
        }
        self.phi_prev[r] = phi
        return StepResult(sum(terms.values()), terms, success | contact, success)


class P2PC(P2PB):
    """B's near-goal shaping with the default time and success weights."""
    REWARD_WEIGHTS = {"approach": 1.0, "torque": 0.05, "time": 0.1, "collision": 10.0, "success": 10.0}


class P2PD(P2PB):
    """B, with speed in the potential everywhere: the kinetic-like term grows as the goal nears."""
    NEAR = 2.0; CH = 1.0; CV = 0.5; CW = 0.2


from wmr_gym.tasks.wall_follow import WallFollowTask


class WFB(WallFollowTask):
    """Wall following with a time penalty (slow progress costs) and larger collision/success."""
    REWARD_WEIGHTS = {"progress": 2.0, "distance": 0.5, "heading": 0.2, "overspeed": 1.0,
                      "torque": 0.1, "collision": 20.0, "success": 20.0, "time": 0.5}

    def evaluate(self, sim):
        res = super().evaluate(sim)
        t = sim.xp.full(self.n, -self.reward_weights["time"] * sim.config.control_dt)
        terms = dict(res.terms); terms["time"] = t
        return StepResult(res.reward + t, terms, res.terminated, res.success)


class P2PE(P2PB):
    """B plus a steeper distance potential within 0.5 m (fine approach pays 3x)."""
    def potential(self, d, eth, v, xp=np, w=0.0):
        near = xp.clip(1.0 - d / self.NEAR, 0.0, 1.0)
        return -(d + 2.0 * xp.minimum(d, 0.5) + near * (self.CH * abs(eth) + self.CV * abs(v) + self.CW * abs(w)))


class WFC(WallFollowTask):
    """Progress weighs 5 (was 2)."""
    REWARD_WEIGHTS = {**WallFollowTask.REWARD_WEIGHTS, "progress": 5.0}


class WFD(WallFollowTask):
    """Distance to the reference line as a shaping potential (k per m), broader on-line band."""
    REWARD_WEIGHTS = {"progress": 2.0, "distance": 2.0, "heading": 0.5, "overspeed": 1.0,
                      "torque": 0.1, "collision": 10.0, "success": 10.0, "shaping": 2.0}
    BAND = 1.0

    def __init__(self, n=1, **kw):
        super().__init__(n, **kw)
        self.ed_prev = np.zeros(n)

    def begin(self, i, episode, sim):
        super().begin(i, episode, sim)
        _, e_d, _ = self.true_errors(sim, commit=False)
        self.ed_prev[i] = sim.row(abs(e_d), i)

    def evaluate(self, sim):
        xp, r = sim.xp, sim.r
        dt = sim.config.control_dt
        wt = self.reward_weights
        progress, e_d, e_th = self.true_errors(sim)
        s0 = self.s0[r]
        ds = progress - (self.s_prev[r] - s0)
        self.s_prev[r] = progress + s0
        plant = sim.plant
        v = plant.v_m_per_s[r]
        a0, a1 = sim.last_action[r, 0], sim.last_action[r, 1]
        contact = plant.in_contact[r]
        on_line = xp.maximum(0.0, 1.0 - abs(e_d) / self.BAND) * xp.maximum(0.0, xp.cos(e_th))
        reached = progress >= self.goal_progress_m
        success = reached & (abs(e_d) < 0.1) & (abs(e_th) < math.radians(5)) & ~contact
        terms = {
            "progress": wt["progress"] * xp.minimum(ds, self.target_speed * dt) * on_line,
            "distance": -wt["distance"] * abs(e_d) * dt,
            "shaping": wt["shaping"] * (self.ed_prev[r] - abs(e_d)),
            "heading": -wt["heading"] * abs(e_th) * dt,
            "overspeed": -wt["overspeed"] * xp.maximum(0.0, v - 1.5 * self.target_speed) * dt,
            "torque": -wt["torque"] * ((a0 * a0 + a1 * a1) / 2) * dt,
            "collision": xp.where(contact, -wt["collision"], 0.0),
            "success": xp.where(success, wt["success"], 0.0),
        }
        self.ed_prev[r] = abs(e_d)
        self._errors = (progress, e_d, e_th)
        self._fresh[:] = True
        return StepResult(sum(terms.values()), terms, success | contact, success)


class P2PF(P2PB):
    """E, but the heading term only within 0.3 m (turn in place at the goal), weight 2."""
    def potential(self, d, eth, v, xp=np, w=0.0):
        near_h = xp.clip(1.0 - d / 0.3, 0.0, 1.0)
        near_v = xp.clip(1.0 - d / 1.0, 0.0, 1.0)
        return -(d + 2.0 * xp.minimum(d, 0.5) + near_h * 2.0 * abs(eth) + near_v * (0.5 * abs(v) + 0.2 * abs(w)))


class WFE(WFD):
    """D with the default per-step distance weight (0.5): only the potential and band added."""
    REWARD_WEIGHTS = {**WFD.REWARD_WEIGHTS, "distance": 0.5, "heading": 0.2}


class WFG(WFD):
    """E plus the heading error to the reference direction as a potential (1 per rad) and a
    stronger per-step heading weight (turn at the corner point)."""
    REWARD_WEIGHTS = {**WFD.REWARD_WEIGHTS, "distance": 0.5, "heading": 2.0, "hshaping": 1.0}

    def __init__(self, n=1, **kw):
        super().__init__(n, **kw)
        self.eth_prev = np.zeros(n)

    def begin(self, i, episode, sim):
        super().begin(i, episode, sim)
        _, _, e_th = self.true_errors(sim, commit=False)
        self.eth_prev[i] = sim.row(abs(e_th), i)

    def evaluate(self, sim):
        res = super().evaluate(sim)
        r = sim.r
        e_th = self._errors[2]
        h = self.reward_weights["hshaping"] * (self.eth_prev[r] - abs(e_th))
        self.eth_prev[r] = abs(e_th)
        terms = dict(res.terms); terms["hshaping"] = h
        return StepResult(res.reward + h, terms, res.terminated, res.success)
