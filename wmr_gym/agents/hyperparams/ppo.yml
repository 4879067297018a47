# PPO hyperparameters, keyed by env id, in rl-zoo3's format; rl-zoo3 reads this file unchanged:
#   python -m rl_zoo3.train --algo ppo --env WMRWallFollow-v1 --gym-packages wmr_gym \
#       -conf wmr_gym/agents/hyperparams/ppo.yml
# From scratch, no demonstrations (agents/README.md, "PPO from scratch", says what mattered):
# * initial action std 0.2 (log_std_init -1.6) of the +/-30 N m range: cruising takes ~1.5 N m
#   (a = 0.05) and std 0.1 explored too little to leave "creep and stop"; std 0.2 still keeps
#   exploration from spinning the robot at full torque;
# * a linearly decaying learning rate (lin_3e-4): at a constant 3e-4 both envs reached their
#   best success and then lost 10-45 points of it;
# * wall following: gamma 0.995 (a 10 s horizon at 20 Hz, long enough to see a corner coming);
# * point to pose: clip_range 0.1 (0.2 reached its best sooner and lost more of it after);
# * point to pose: gamma 0.98 (a 2.5 s horizon at 20 Hz) and 6 M timesteps: at 0.995 (a 10 s
#   horizon, longer than the 3-6 s episodes) arriving sooner was worth little and the policy
#   drove gently, 2.3 times the task bound; gamma 0.95 did not learn in 3 M;
#   0.98 over 3 M reached 87% held-out (it stopped short of the goal's 0.15 m), over 6 M 99%;
#   gae_lambda 0.98 with it (advantages over ~25 steps rather than ~15): closer to the bound
#   on seed 0 (1.45x against 1.74x), not clearly on seed 1 (1.59x against 1.61x);
# * point to pose -v3 (the shaping counts the heading error at every distance): 9 M timesteps;
#   on -v2 a policy reached goals behind the robot by turning round and spinning at the goal;
# * point to pose: the policy sees only the goal-relative fields (wmr_gym.sb3.ObservationFields),
#   not the absolute pose estimate and goal (the classical controllers read those);
# * point to pose: train on -v2 or later, whose reward charges lateral skid (5 per second): on -v1 every
#   setting peaked at 92-96% and lost 5-25 points after (skids corrupting dead reckoning);
#   the same settings on -v2 did not (agents/README.md; the -v1 entry stays for its runs);
# 128 envs x 64 steps per rollout (8192 samples, 4 minibatches of 2048, 10 epochs): sized for
# the native vector env (agents.train --vec-env native, the default).
WMRWallFollow-v1: &wall_follow
  n_envs: 128
  n_timesteps: !!float 3e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.995}"
  n_steps: 64
  batch_size: 2048
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  ent_coef: 0.0
  clip_range: 0.2
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.6, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs: {}

WMRWallFollow-v2:
  <<: *wall_follow
  # the precision term held at 0 for the first half (wmr_gym.sb3.RewardCurriculum): on from
  # the start, PPO learned to creep; once the task is learned it tightens the line
  callback:
    - wmr_gym.sb3.RewardCurriculum:
        hold: {precision: 0.0}
        until_fraction: 0.5

WMRPointToPose-v3: &point_to_pose
  n_envs: 128
  n_timesteps: !!float 9e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.98}"
  n_steps: 64
  batch_size: 2048
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.98
  learning_rate: lin_3e-4
  ent_coef: 0.0
  clip_range: 0.1
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.6, net_arch=dict(pi=[64, 64], vf=[64, 64]),
    features_extractor_class=__import__('wmr_gym.sb3', fromlist=['ObservationFields']).ObservationFields,
    features_extractor_kwargs=dict(env_id='WMRPointToPose-v3', fields=['goal_x_robot',
    'goal_y_robot', 'cos_heading_error', 'sin_heading_error', 'goal_distance', 'speed',
    'yaw_rate', 'last_action_left', 'last_action_right']))"
  env_kwargs: {}

WMRPointToPose-v2:  # the settings of its runs (0.6.0); its own ObservationFields id
  <<: *point_to_pose
  n_timesteps: !!float 6e6
  policy_kwargs: "dict(log_std_init=-1.6, net_arch=dict(pi=[64, 64], vf=[64, 64]),
    features_extractor_class=__import__('wmr_gym.sb3', fromlist=['ObservationFields']).ObservationFields,
    features_extractor_kwargs=dict(env_id='WMRPointToPose-v2', fields=['goal_x_robot',
    'goal_y_robot', 'cos_heading_error', 'sin_heading_error', 'goal_distance', 'speed',
    'yaw_rate', 'last_action_left', 'last_action_right']))"

WMRPointToPose-v1:  # the settings of its runs (v2's before 0.6.0); its own ObservationFields id
  <<: *point_to_pose
  n_timesteps: !!float 3e6
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.995}"
  gamma: 0.995
  gae_lambda: 0.95
  policy_kwargs: "dict(log_std_init=-1.6, net_arch=dict(pi=[64, 64], vf=[64, 64]),
    features_extractor_class=__import__('wmr_gym.sb3', fromlist=['ObservationFields']).ObservationFields,
    features_extractor_kwargs=dict(env_id='WMRPointToPose-v1', fields=['goal_x_robot',
    'goal_y_robot', 'cos_heading_error', 'sin_heading_error', 'goal_distance', 'speed',
    'yaw_rate', 'last_action_left', 'last_action_right']))"
