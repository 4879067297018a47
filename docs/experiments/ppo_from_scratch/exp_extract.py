import torch as th, gymnasium as gym, numpy as np
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
import wmr_gym

class Select(BaseFeaturesExtractor):
    def __init__(self, observation_space, index):
        super().__init__(observation_space, len(index))
        self.register_buffer("index", th.as_tensor(index, dtype=th.long))
    def forward(self, obs):
        return obs.index_select(-1, self.index)

def attach(hp, env_id, fields):
    env = gym.make(env_id)
    layout = env.unwrapped.task.layout if hasattr(env.unwrapped, "task") else None
    names = [f.name for f in env.unwrapped.sim.task.layout.fields] if layout is None else [f.name for f in layout.fields]
    idx = [names.index(f) for f in fields]
    hp["policy_kwargs"]["features_extractor_class"] = Select
    hp["policy_kwargs"]["features_extractor_kwargs"] = dict(index=idx)
