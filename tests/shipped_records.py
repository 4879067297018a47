"""The check both shipped from-scratch policies' records must pass (issue 10's "must show")."""

import json

import gymnasium as gym

from wmr_gym.evaluation import run_episode
from wmr_gym.pretrained import PRETRAINED_DIR, load_pretrained


def check_from_scratch_record(env_id: str) -> tuple[dict, list]:
    """The record says: no demonstrations, >= 95% over 100 seeds disjoint from training (the
    training envs are seeded 0..n_envs-1, the evaluation callback 10000..), a wall time under
    15 minutes; and the shipped model with its statistics, re-run on those 100 held-out seeds
    (deterministic policy, seeded episodes), reaches exactly the recorded success rate.
    Returns the record and the re-run episodes."""
    rec = json.loads((PRETRAINED_DIR / f"{env_id}.json").read_text())
    assert rec["env"] == env_id and rec["demonstrations"] is False
    assert "--bc-transitions" not in rec["command"] and "-i " not in rec["command"]
    ev = rec["evaluation"]
    assert ev["episodes"] == 100 and ev["success_rate"] >= 0.95
    assert rec["eval_seed"] >= rec["n_envs"] and rec["eval_seed"] + 100 <= 10000
    assert 0 < rec["wall_time_s"] < 15 * 60
    pol = load_pretrained(env_id)
    env = gym.make(env_id)
    seeds = range(rec["eval_seed"], rec["eval_seed"] + ev["episodes"])
    episodes = [run_episode(env, pol, s) for s in seeds]
    assert sum(e.success for e in episodes) / ev["episodes"] == ev["success_rate"]
    return rec, episodes
