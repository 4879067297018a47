# PPO hyperparameters, keyed by env id, in rl-zoo3's format; rl-zoo3 reads this file unchanged:
#   python -m rl_zoo3.train --algo ppo --env WMRWallFollow-v1 --gym-packages wmr_gym \
#       -conf agents/hyperparams/ppo.yml
# The envs' useful torques are a few N m of the +/-30 N m range: a small initial action std
# (log_std_init -2.3, std 0.1) keeps exploration from spinning the robot at full torque.
# 128 envs x 64 steps per rollout (8192 samples, 4 minibatches of 2048, 10 epochs): sized for
# the native vector env (agents.train --vec-env native, the default), where one vector step of
# 128 robots costs little more than a few single-env steps; PPO's update then dominates less.
# (The pretrained policies were trained with 8 envs x 256 steps, batch 256: agents/pretrained.)
WMRWallFollow-v1:
  n_envs: 128
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  n_steps: 64
  batch_size: 2048
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.3, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs: {}

WMRPointToPose-v1:
  n_envs: 128
  n_timesteps: !!float 3e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.995}"
  n_steps: 64
  batch_size: 2048
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.3, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs: {}
