WMRWallFollow-v2:
  batch_size: 256
  buffer_size: 400000
  callback:
  - wmr_gym.sb3.RewardCurriculum:
      hold:
        precision: 0.0
      until_fraction: 0.9
  ent_coef: auto
  env_kwargs: {}
  gamma: 0.995
  gradient_steps: 1
  learning_rate: 0.0003
  learning_starts: 10000
  n_envs: 16
  n_timesteps: 400000.0
  normalize: '{''norm_obs'': True, ''norm_reward'': False}'
  policy: MlpPolicy
  policy_kwargs: dict(log_std_init=-1.6, net_arch=[128, 128])
  tau: 0.01
  train_freq: 1
  use_sde: true
