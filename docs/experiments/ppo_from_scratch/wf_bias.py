"""Signed straight-wall distance error of a WF policy: bias (mean) vs spread (std)."""
import sys, numpy as np, gymnasium as gym
import wmr_gym
from wmr_gym.agents.policy import load_policy
from wmr_gym.evaluation import corner_zone, ACQUIRED_M

path = sys.argv[1]; seeds = range(int(sys.argv[2]), int(sys.argv[3]))
env_id = sys.argv[4] if len(sys.argv) > 4 else "WMRWallFollow-v1"
env = gym.make(env_id)
pol = load_policy(path, env=env)
allv, means, stds, coll, succ, speeds = [], [], [], 0, 0, []
for s in seeds:
    obs, info = env.reset(seed=s)
    near = corner_zone(env.unwrapped.world, float(info["reference_distance_m"]))[1]
    acq = False; es = []; st = None
    while True:
        a, st = pol.predict(obs, state=st, deterministic=True)
        obs, r, term, trunc, info = env.step(a)
        e = float(info["distance_error_m"])
        if not near(*map(float, info["pose"][:2])):
            acq = acq or abs(e) < ACQUIRED_M
            if acq: es.append(e); speeds.append(float(np.mean(info["wheel_speed_rad_per_s"])))
        if term or trunc: break
    coll += bool(info["collision"]); succ += bool(info["is_success"])
    es = np.array(es); allv.append(es); means.append(es.mean()); stds.append(es.std())
a = np.concatenate(allv)
print(f"{path}: success {succ}/{len(seeds)} coll {coll}; straight RMS {np.sqrt(np.mean(a**2))*100:.2f} cm, "
      f"mean {a.mean()*100:+.2f} cm, std {a.std()*100:.2f} cm; per-episode mean {np.mean(means)*100:+.2f} "
      f"(min {np.min(means)*100:+.2f} max {np.max(means)*100:+.2f}); per-episode std median {np.median(stds)*100:.2f} cm")
