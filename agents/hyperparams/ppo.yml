# PPO hyperparameters, keyed by env id, in rl-zoo3's format; rl-zoo3 reads this file unchanged:
#   python -m rl_zoo3.train --algo ppo --env WMRWallFollow-v0 --gym-packages wmr_gym \
#       -conf agents/hyperparams/ppo.yml
# The envs' useful torques are a few N m of the +/-30 N m range: a small initial action std
# (log_std_init -2.3, std 0.1) keeps exploration from spinning the robot at full torque.
WMRWallFollow-v0:
  n_envs: 8
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.3, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs: {}

WMRPointToPose-v0:
  n_envs: 8
  n_timesteps: !!float 3e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.995}"
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.3, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs: {}
