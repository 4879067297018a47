import sys, numpy as np, gymnasium as gym
sys.path.insert(0, __import__("os").path.dirname(__import__("os").path.abspath(__file__)))  # was /work/exp when run
import wmr_gym, exp_extract
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize
from wmr_gym.sb3 import make_sb3_vec_env
path = sys.argv[1]
model = PPO.load(path.replace(".json", ".zip"), device="cpu")
vn = VecNormalize.load(path.replace(".json", ".vn.pkl"), make_sb3_vec_env("WMRPointToPose-v1", 1, seed=0)); vn.training = False
for s in range(1000, 1030):
    env = gym.make("WMRPointToPose-v1"); o, _ = env.reset(seed=s); skids = 0
    while True:
        a, _ = model.predict(vn.normalize_obs(o), deterministic=True)
        o, r, te, tr, info = env.step(a); skids += int(info["skidding"])
        if te or tr: break
    p, e = info["pose"], info["pose_estimate"]
    dr = np.hypot(*(p[:2] - e[:2])); dth = np.degrees((p[2] - e[2] + np.pi) % (2*np.pi) - np.pi)
    print(s, info["is_success"], "d=%.3f" % info["position_error_m"], "DR pos err %.3f, heading err %.1f deg, skid steps %d, steps %d" % (dr, dth, skids, info["time_s"] / 0.05))
