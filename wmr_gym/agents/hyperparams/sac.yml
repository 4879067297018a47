# SAC hyperparameters, keyed by env id, in rl-zoo3's format (its own goal envs, e.g.
# FetchReach-v1 in rl-zoo3's sac.yml, are configured the same way); agents.train reads it
# (python -m agents.train --algo sac --env ID) and so does rl-zoo3:
#   python -m rl_zoo3.train --algo sac --env WMRPointToPoseGoal-v1 --gym-packages wmr_gym \
#       -conf agents/hyperparams/sac.yml
#
# WMRPointToPoseGoal-v1 (Dict observation), SAC + HER. Sized for CPU throughput. One run of
# this entry (dense reward, stopped at 187k timesteps, 38 min) reached 0% success on 100
# held-out seeds; a sparse-reward run was screened for 21k timesteps: agents/README.md.
# * HER relabels with the env's compute_reward, which needs the stop condition (|v|, |w|) and
#   the contact from each stored transition's info: copy_info_dict=True is required (without it
#   SB3 passes empty dicts, an error; agents.train refuses such a file). Over the native vector
#   env agents.train passes info_keys=wmr_gym.tasks.point_to_pose_goal.GOAL_INFO_KEYS, which
#   keeps those dicts to 3 entries (a full single-env info costs ~35 us per relabelled sample
#   to deep-copy); with rl-zoo3 (SB3's vector envs of single envs) the infos are complete.
# * Observations normalised per key (VecNormalize over the Dict); SB3 stores the raw
#   observations, HER relabels raw goals and normalises when it samples. Rewards unscaled.
# * learning_starts must pass the end of the first episodes (max_episode_steps per sub-env):
#   SB3's HER cannot sample before one episode is complete. Training episodes are cut at 300
#   steps (15 s; the baseline needs ~7 s): more, shorter episodes per update; evaluation uses
#   the id's 600.
# * 16 robots per vector step (cheap on the native vector env) and 2 gradient steps per vector
#   step: gradient steps are the CPU's cost (~20-40 ms each on one core here); buffer_size
#   bounds HER's per-sample scan of the buffer.
# * gamma 0.99: the baseline needs ~140 control steps (7 s) to reach and stop at a goal.
WMRPointToPoseGoal-v1:
  n_envs: 16
  n_timesteps: !!float 6e5
  policy: 'MultiInputPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  buffer_size: 600000
  batch_size: 256
  learning_rate: !!float 1e-3
  gamma: 0.99
  tau: 0.05
  ent_coef: 'auto'
  train_freq: 1
  gradient_steps: 2
  learning_starts: 4800
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(goal_selection_strategy='future', n_sampled_goal=4, copy_info_dict=True)"
  policy_kwargs: "dict(net_arch=[256, 256])"
  env_kwargs: {reward_type: 'dense', max_episode_steps: 300}

# The flat ids (Box observations; the tasks' own shaped rewards), plain SAC from scratch, with
# what PPO's runs taught (ppo.yml): point to pose sees only its goal-relative fields
# (wmr_gym.sb3.ObservationFields), wall following discounts with gamma 0.995. Exploration is
# gSDE (use_sde) starting at std 0.2 (log_std_init -1.6), as PPO's: SAC's default unit std
# explores at +/-30 N m. 16 robots per vector step, 1 gradient step per vector step (16 env
# steps), 128x128 networks: ~1,000 timesteps/s on 2 cores here, 400k timesteps in ~6-7 min.
# Results (one seed each on the v1 ids, three seeds each on the v2 ids, 400k timesteps):
# agents/README.md, "SAC from scratch": not learned in that budget (v2: 0-2% wall following,
# 0-4% point to pose). The v2 entries are the v1 entries' settings.
WMRPointToPose-v2: &point_to_pose
  n_envs: 16
  n_timesteps: !!float 4e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  buffer_size: 400000
  batch_size: 256
  learning_rate: !!float 3e-4
  gamma: 0.995
  tau: 0.01
  ent_coef: 'auto'
  train_freq: 1
  gradient_steps: 1
  learning_starts: 10000
  use_sde: True
  policy_kwargs: "dict(log_std_init=-1.6, net_arch=[128, 128],
    features_extractor_class=__import__('wmr_gym.sb3', fromlist=['ObservationFields']).ObservationFields,
    features_extractor_kwargs=dict(env_id='WMRPointToPose-v2', fields=['goal_x_robot',
    'goal_y_robot', 'cos_heading_error', 'sin_heading_error', 'goal_distance', 'speed',
    'yaw_rate', 'last_action_left', 'last_action_right']))"
  env_kwargs: {}

WMRPointToPose-v3:  # v2's settings (not run on v3); its own ObservationFields env id
  <<: *point_to_pose
  policy_kwargs: "dict(log_std_init=-1.6, net_arch=[128, 128],
    features_extractor_class=__import__('wmr_gym.sb3', fromlist=['ObservationFields']).ObservationFields,
    features_extractor_kwargs=dict(env_id='WMRPointToPose-v3', fields=['goal_x_robot',
    'goal_y_robot', 'cos_heading_error', 'sin_heading_error', 'goal_distance', 'speed',
    'yaw_rate', 'last_action_left', 'last_action_right']))"

WMRPointToPose-v1:  # v2's settings; its own ObservationFields env id
  <<: *point_to_pose
  policy_kwargs: "dict(log_std_init=-1.6, net_arch=[128, 128],
    features_extractor_class=__import__('wmr_gym.sb3', fromlist=['ObservationFields']).ObservationFields,
    features_extractor_kwargs=dict(env_id='WMRPointToPose-v1', fields=['goal_x_robot',
    'goal_y_robot', 'cos_heading_error', 'sin_heading_error', 'goal_distance', 'speed',
    'yaw_rate', 'last_action_left', 'last_action_right']))"

WMRWallFollow-v1: &wall_follow
  n_envs: 16
  n_timesteps: !!float 4e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  buffer_size: 400000
  batch_size: 256
  learning_rate: !!float 3e-4
  gamma: 0.995
  tau: 0.01
  ent_coef: 'auto'
  train_freq: 1
  gradient_steps: 1
  learning_starts: 10000
  use_sde: True
  policy_kwargs: "dict(log_std_init=-1.6, net_arch=[128, 128])"
  env_kwargs: {}

WMRWallFollow-v2:  # v1's settings, with PPO's curriculum: the precision term held at 0 for the first half
  <<: *wall_follow
  callback:
    - wmr_gym.sb3.RewardCurriculum:
        hold: {precision: 0.0}
        until_fraction: 0.5
