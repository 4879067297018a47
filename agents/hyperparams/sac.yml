# SAC hyperparameters, keyed by env id, in rl-zoo3's format (its own goal envs, e.g.
# FetchReach-v1 in rl-zoo3's sac.yml, are configured the same way); rl-zoo3 reads this file:
#   python -m rl_zoo3.train --algo sac --env WMRPointToPoseGoal-v0 --gym-packages wmr_gym \
#       -conf agents/hyperparams/sac.yml
# Not tuned yet: no run of these has been made (the issue's SAC + HER run is to come).
#
# WMRPointToPoseGoal-v0 (Dict observation; sparse reward 0 on success, else -1 per step):
# * HER relabels with the env's compute_reward, which needs the stop condition (|v|, |w|) and
#   the contact from each stored transition's info: copy_info_dict=True is required (without it
#   SB3 passes empty dicts, an error). Over the native vector env (wmr_gym.sb3) also pass
#   info_keys=wmr_gym.tasks.point_to_pose_goal.GOAL_INFO_KEYS, which keeps those dicts to 3
#   entries (a full single-env info costs ~35 us per relabelled sample to deep-copy).
# * normalize the observations only: relabelled rewards come unscaled from compute_reward.
# * learning_starts must pass the end of the first episodes (600 steps each, per sub-env):
#   SB3's HER cannot sample before one episode is complete.
# * gamma 0.99: the baseline needs ~140 control steps (7 s) to reach and stop at a goal.
WMRPointToPoseGoal-v0:
  n_envs: 4
  n_timesteps: !!float 5e5
  policy: 'MultiInputPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  buffer_size: 1000000
  batch_size: 256
  learning_rate: !!float 1e-3
  gamma: 0.99
  tau: 0.05
  ent_coef: 'auto'
  train_freq: 1
  gradient_steps: 1
  learning_starts: 5000
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(goal_selection_strategy='future', n_sampled_goal=4, copy_info_dict=True)"
  policy_kwargs: "dict(net_arch=[256, 256, 256])"
  env_kwargs: {reward_type: 'sparse'}
