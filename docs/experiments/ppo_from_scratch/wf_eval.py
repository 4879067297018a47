"""A harness WF model on the benchmark's measures: held-out seeds, straight-wall RMS, collisions."""
import sys, pickle, numpy as np, gymnasium as gym
sys.path.insert(0, __import__("os").path.dirname(__import__("os").path.abspath(__file__)))
import wmr_gym
from stable_baselines3 import PPO
from wmr_gym.evaluation import run_episode

base = sys.argv[1]; seeds = range(int(sys.argv[2]), int(sys.argv[3]))
model = PPO.load(base + ".zip", device="cpu")
vn = pickle.load(open(base + ".vn.pkl", "rb"))
m, v, c, eps = vn.obs_rms.mean, vn.obs_rms.var, vn.clip_obs, vn.epsilon

class Pol:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        o = np.clip((obs - m) / np.sqrt(v + eps), -c, c).astype(np.float32)
        a, _ = model.predict(o, deterministic=deterministic)
        return a, state

env = gym.make("WMRWallFollow-v1")
recs = [run_episode(env, Pol(), s) for s in seeds]
succ = np.mean([r.success for r in recs]); coll = sum(r.collision for r in recs)
rms = np.array([r.tracking_error_rms_straight_m for r in recs])
print(base, f"success {succ:.2f} collisions {coll} straight RMS mean {np.nanmean(rms)*100:.2f} cm median {np.nanmedian(rms)*100:.2f} max {np.nanmax(rms)*100:.2f} cm (n={len(recs)})")
