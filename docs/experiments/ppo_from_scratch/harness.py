"""Scratch PPO experiment harness (not part of the repo)."""
import argparse, json, sys, time, importlib
import numpy as np, torch, gymnasium as gym
sys.path.insert(0, __import__("os").path.dirname(__import__("os").path.abspath(__file__)))  # was /work/exp when run
import wmr_gym
from wmr_gym.sb3 import make_sb3_vec_env, EnvMetricsCallback
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize
from stable_baselines3.common.callbacks import BaseCallback
from gymnasium.vector import AutoresetMode

p = argparse.ArgumentParser()
p.add_argument("--env", required=True)
p.add_argument("--task", default=None, help="module:Class to register as env id --env")
p.add_argument("-n", type=float, default=2e6)
p.add_argument("--n-envs", type=int, default=128)
p.add_argument("--hp", default="{}")
p.add_argument("--env-kwargs", default="{}")
p.add_argument("--eval-env", default=None)
p.add_argument("--seed", type=int, default=0)
p.add_argument("--out", default=None)
p.add_argument("--no-norm-reward", action="store_true")
p.add_argument("--fields", default=None, help="comma list of obs fields for the policy")
a = p.parse_args()
torch.set_num_threads(1)
if a.task:
    wmr_gym.register_task(a.env, a.task)
ek = json.loads(a.env_kwargs)
hp = dict(n_steps=64, batch_size=2048, n_epochs=10, gamma=0.99, gae_lambda=0.95, learning_rate=3e-4,
          ent_coef=0.0, clip_range=0.2, max_grad_norm=0.5,
          policy_kwargs=dict(log_std_init=-2.3, net_arch=dict(pi=[64, 64], vf=[64, 64])))
user = json.loads(a.hp)
pk = user.pop("policy_kwargs", {})
hp.update(user); hp["policy_kwargs"].update(pk)
if isinstance(hp["learning_rate"], str) and hp["learning_rate"].startswith("lin_"):
    _lr0 = float(hp["learning_rate"][4:]); hp["learning_rate"] = lambda f: f * _lr0
venv = make_sb3_vec_env(a.env, a.n_envs, seed=a.seed, env_kwargs=ek)
if a.fields:
    from exp_extract import attach
    attach(hp, a.env, a.fields.split(","))
venv = VecNormalize(venv, norm_obs=True, norm_reward=not a.no_norm_reward, gamma=hp["gamma"])

class Log(BaseCallback):
    def __init__(self):
        super().__init__(); self.eps = []; self.t0 = time.time(); self.rows = []
    def _on_step(self):
        for info in self.locals["infos"]:
            m = info.get("episode_metrics")
            if m is not None:
                self.eps.append((float(bool(info.get("is_success"))), m.get("collided", 0.0), info.get("episode", {}).get("l", np.nan)))
        return True
    def _on_rollout_end(self):
        if self.model.num_timesteps // 8192 % 12 != 0 or not self.eps: return
        e = np.array(self.eps[-300:])
        row = dict(t=self.model.num_timesteps, wall=round(time.time() - self.t0, 1), succ=round(e[:, 0].mean(), 3), coll=round(e[:, 1].mean(), 3), n=len(self.eps),
                   std=[round(float(x), 3) for x in self.model.policy.log_std.exp().detach()])
        if self.model.num_timesteps // 8192 % 48 == 0:
            row["det"] = evaluate(a.eval_env or a.env, n=50, seed=20000)["success"]
        self.rows.append(row); print(json.dumps(row), flush=True)

# held-out evaluation: seeds 1000..1099, deterministic, first episode of each robot
def evaluate(env_id, n=100, seed=1000):
    ev = make_sb3_vec_env(env_id, n, seed=seed)
    obs = ev.reset(); done = np.zeros(n, bool); succ = np.zeros(n); coll = np.zeros(n); length = np.zeros(n)
    extra = {k: np.full(n, np.nan) for k in ("tracking", "time")}
    steps = 0
    while not done.all():
        act, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
        obs, r, d, infos = ev.step(act); steps += 1
        for i in np.flatnonzero(d & ~done):
            succ[i] = bool(infos[i].get("is_success")); coll[i] = infos[i]["episode_metrics"].get("collided", 0); length[i] = steps
        done |= d
    return dict(success=succ.mean(), collision=coll.mean(), mean_len=length.mean(), mean_len_succ=float(length[succ > 0].mean()) if succ.any() else None)

cb = Log()
model = PPO("MlpPolicy", venv, seed=a.seed, verbose=0, device="cpu", **hp)
t0 = time.time()
model.learn(int(a.n), callback=[cb])
train_s = time.time() - t0

res = dict(args=vars(a), train_s=round(train_s, 1), fps=round(model.num_timesteps / train_s), curve=cb.rows,
           eval=evaluate(a.eval_env or a.env))
print(json.dumps(res["eval"]), "train_s", res["train_s"], "fps", res["fps"], flush=True)
if a.out:
    json.dump(res, open(a.out, "w"), indent=1)
    model.save(a.out.replace(".json", ".zip")); venv.save(a.out.replace(".json", ".vn.pkl"))
