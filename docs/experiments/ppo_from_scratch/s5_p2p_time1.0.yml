WMRPointToPose-v2:
  batch_size: 2048
  callback:
  - wmr_gym.sb3.RewardCurriculum:
      hold:
        time: 0.1
      until_fraction: 0.5
  clip_range: 0.1
  ent_coef: 0.0
  env_kwargs:
    reward_weights:
      time: 1.0
  gae_lambda: 0.95
  gamma: 0.995
  learning_rate: lin_3e-4
  max_grad_norm: 0.5
  n_envs: 128
  n_epochs: 10
  n_steps: 64
  n_timesteps: 3000000.0
  normalize: '{''norm_obs'': True, ''norm_reward'': True, ''gamma'': 0.995}'
  policy: MlpPolicy
  policy_kwargs: dict(log_std_init=-1.6, net_arch=dict(pi=[64, 64], vf=[64, 64]),
    features_extractor_class=__import__('wmr_gym.sb3', fromlist=['ObservationFields']).ObservationFields,
    features_extractor_kwargs=dict(env_id='WMRPointToPose-v2', fields=['goal_x_robot',
    'goal_y_robot', 'cos_heading_error', 'sin_heading_error', 'goal_distance', 'speed',
    'yaw_rate', 'last_action_left', 'last_action_right']))
