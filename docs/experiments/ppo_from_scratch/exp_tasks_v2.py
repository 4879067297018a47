"""Reward variants for point to pose (issue 10, session 4)."""
import numpy as np
from wmr_gym.tasks.point_to_pose import PointToPoseTask
from wmr_gym.tasks.base import StepResult


class P2PSkid(PointToPoseTask):
    """The registered reward plus a skid penalty per second of lateral skid (which corrupts dead
    reckoning: the failures of the -v1 policies)."""
    REWARD_WEIGHTS = {**PointToPoseTask.REWARD_WEIGHTS, "skid": 5.0}

    def evaluate(self, sim):
        res = super().evaluate(sim)
        xp, r = sim.xp, sim.r
        skid = xp.where(sim.plant.skidding[r], -self.reward_weights["skid"] * sim.config.control_dt, 0.0)
        terms = {**res.terms, "skid": skid}
        return StepResult(res.reward + skid, terms, res.terminated, res.success)


class P2PSkidT(P2PSkid):
    """Skid penalty and a time weight of 0.5 per second (speed, as the benchmark scores it)."""
    REWARD_WEIGHTS = {**P2PSkid.REWARD_WEIGHTS, "time": 0.5}


import math
from wmr_gym.tasks.wall_follow import WallFollowTask


class WFPrec(WallFollowTask):
    """Half the progress reward as registered (fading to nothing 0.5 m off the line), half only
    within a few cm of it (fading to nothing 5 cm off): precision pays, the wide band still leads
    to the line."""

    def evaluate(self, sim):
        res = super().evaluate(sim)
        xp, r = sim.xp, sim.r
        progress, e_d, e_th = self._errors
        wide = xp.maximum(0.0, 1.0 - abs(e_d) / 0.5)
        tight = xp.maximum(0.0, 1.0 - abs(e_d) / 0.05)
        old = res.terms["progress"]
        # old = base * wide * cos+ ; new = base * (0.5 wide + 0.5 tight) * cos+
        with np.errstate(invalid="ignore", divide="ignore"):
            new = xp.where(wide > 0, old * (0.5 + 0.5 * tight / xp.maximum(wide, 1e-9)), 0.0)
        terms = {**res.terms, "progress": new}
        return StepResult(res.reward - old + new, terms, res.terminated, res.success)


class WFBonus(WallFollowTask):
    """The registered reward plus a precision bonus: progress counted again (weight 1) when
    within 5 cm of the line, fading linearly to nothing at 5 cm."""

    def evaluate(self, sim):
        res = super().evaluate(sim)
        xp, r = sim.xp, sim.r
        progress, e_d, e_th = self._errors
        base = res.terms["progress"] / self.reward_weights["progress"]  # min(ds, v dt) * on_line
        wide = xp.maximum(0.0, 1.0 - abs(e_d) / 0.5)
        tight = xp.maximum(0.0, 1.0 - abs(e_d) / 0.05)
        with np.errstate(invalid="ignore", divide="ignore"):
            bonus = xp.where(wide > 0, 1.0 * base * tight / xp.maximum(wide, 1e-9), 0.0)
        terms = {**res.terms, "precision": bonus}
        return StepResult(res.reward + bonus, terms, res.terminated, res.success)


class P2PSkidS(P2PSkid):
    """Skid penalty and a success bonus of 30 (not 10): with gamma 0.995, arriving sooner is
    worth three times as much (speed, without a per-step penalty)."""
    REWARD_WEIGHTS = {**P2PSkid.REWARD_WEIGHTS, "success": 30.0}
