import sys, numpy as np, gymnasium as gym
import wmr_gym
from wmr_gym.agents.policy import load_policy
from wmr_gym.evaluation import corner_zone
path, seed = sys.argv[1], int(sys.argv[2])
env = gym.make("WMRWallFollow-v1"); pol = load_policy(path, env=env)
obs, info = env.reset(seed=seed)
near = corner_zone(env.unwrapped.world, float(info["reference_distance_m"]))[1]
rows = []; st=None
while True:
    a, st = pol.predict(obs, state=st, deterministic=True)
    obs, r, term, trunc, info = env.step(a)
    rows.append((float(info["distance_error_m"]), near(*map(float, info["pose"][:2])), float(info["speed_m_per_s"]) if "speed_m_per_s" in info else np.nan))
    if term or trunc: break
e = np.array([r[0] for r in rows]); c = np.array([r[1] for r in rows])
print(len(e), "steps; success", info["is_success"])
for i in range(0, len(e), 10):
    print(f"t={i*0.05:5.1f}s e={np.mean(e[i:i+10])*100:+6.1f}cm corner={c[i:i+10].any()}", end=" | " if (i//10)%4!=3 else "\n")
