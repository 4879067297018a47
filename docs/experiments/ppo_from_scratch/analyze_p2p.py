import sys, numpy as np
sys.path.insert(0, __import__("os").path.dirname(__import__("os").path.abspath(__file__)))  # was /work/exp when run
import wmr_gym
from wmr_gym.sb3 import make_sb3_vec_env
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize
env_id, path = sys.argv[1], sys.argv[2]
if len(sys.argv) > 3: wmr_gym.register_task(env_id, sys.argv[3])
import exp_extract; model = PPO.load(path.replace(".json", ".zip"), device="cpu")
n = 100
ev = make_sb3_vec_env(env_id, n, seed=1000, info_keys=("position_error_m", "heading_error_rad"))
vn = VecNormalize.load(path.replace(".json", ".vn.pkl"), ev); vn.training = False
obs = ev.reset(); done = np.zeros(n, bool); steps = 0; last = [None]*n
while not done.all():
    act, _ = model.predict(vn.normalize_obs(obs), deterministic=True)
    obs, r, d, infos = ev.step(act); steps += 1
    for i in np.flatnonzero(d & ~done):
        inf = infos[i]
        last[i] = (steps, bool(inf.get("is_success")), round(inf.get("position_error_m"), 3), round(np.degrees(inf.get("heading_error_rad")), 1))
    done |= d
fails = [x for x in last if not x[1]]
print("success", sum(x[1] for x in last), "fails:", fails[:30])
