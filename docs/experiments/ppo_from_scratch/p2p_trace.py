"""Per-step trace of a point-to-pose PPO model (every second step): true and estimated distance (m), heading error (deg), speed (m/s), yaw rate (rad/s), action.

    python docs/experiments/ppo_from_scratch/p2p_trace.py MODEL.zip SEED [SEED ...]
"""
import sys, numpy as np, gymnasium as gym
from wmr_gym.agents.policy import load_policy
path = sys.argv[1]; seeds = [int(s) for s in sys.argv[2:]]
env = gym.make("WMRPointToPose-v2"); pol = load_policy(path, env=env)
for seed in seeds:
    obs, info = env.reset(seed=seed)
    st=None; rows=[]
    while True:
        a, st = pol.predict(obs, state=st, deterministic=True)
        obs, r, term, trunc, info = env.step(a)
        rows.append((float(info["position_error_m"]), float(obs[4]), float(np.degrees(info["heading_error_rad"])), float(obs[5]), float(obs[6]), *map(float,a)))
        if term or trunc: break
    print("seed", seed, "steps", len(rows), "success", info["is_success"])
    for i,(d,de,h,v,w,a0,a1) in enumerate(rows):
        if i%2==0: print(f" t={i*0.05:4.2f} d={d:5.2f} de={de:5.2f} h={h:+6.1f} v={v:+5.2f} w={w:+5.2f} a=({a0:+.2f},{a1:+.2f})")
