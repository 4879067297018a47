"""Final P2P seed models: deterministic vs stochastic, failure distances (100 held-out seeds)."""
import sys, numpy as np, gymnasium as gym
import wmr_gym
from wmr_gym.agents.policy import load_policy
from wmr_gym.evaluation import run_episode
path, det = sys.argv[1], sys.argv[2] == "det"
env_id = sys.argv[3] if len(sys.argv) > 3 else "WMRPointToPose-v1"
pol = load_policy(path, env=env_id)
env = gym.make(env_id)
succ, fails = 0, []
for s in range(1000, 1100):
    r = run_episode(env, pol, s, deterministic=det)
    if r.success: succ += 1
    else: fails.append((s, round(float(r.final_position_error_m), 3), round(r.final_heading_error_deg,1), round(r.beyond_grip_fraction,2), r.collision))
print(path, "det" if det else "stoch", "success", succ, "fails", fails[:25])
