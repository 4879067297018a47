batch_size: 256
buffer_size: 600000
ent_coef: auto
env_kwargs:
  max_episode_steps: 300
  reward_type: sparse
gamma: 0.99
gradient_steps: 2
learning_rate: 0.001
learning_starts: 4800
n_envs: 16
n_timesteps: 600000
normalize:
  norm_obs: true
  norm_reward: false
policy: MultiInputPolicy
policy_kwargs:
  net_arch:
  - 256
  - 256
replay_buffer_class: HerReplayBuffer
replay_buffer_kwargs:
  copy_info_dict: true
  goal_selection_strategy: future
  n_sampled_goal: 4
tau: 0.05
train_freq: 1
