# RL Baselines3 Zoo hyperparameters for RoadRide-v0: the recipe of the shipped PPO policy
# (models/ppo-full/config.json; preset ppo-full of roadenv/training/presets.py, trained 16 M
# steps with the full observation, the four-wheel road preview and the tyre-load weight
# raised to 0.55). tests/training/test_zoo.py checks every value against those files.
#
#   python -m rl_zoo3.train --algo ppo --env RoadRide-v0 --gym-packages roadenv \
#       -conf hyperparams/ppo.yml
#
# rl-zoo3 steps a DummyVecEnv of single envs (train.py uses the native SB3 VecEnv: the
# same episodes, about 3x faster), so its wall time is longer than train.py's.
RoadRide-v0:
  env_kwargs:
    obs_mode: full
    preview_points: 10
    preview_distance: 3.0
    preview_rear: true
    reward:
      tyre: 0.55
  n_envs: 32
  n_timesteps: !!float 1.6e7
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0, 'clip_reward': 10.0}"
  learning_rate: !!float 3e-4
  n_steps: 512
  batch_size: 4096
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
  use_sde: false
  sde_sample_freq: -1
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), activation_fn=nn.Tanh, log_std_init=-1.0, ortho_init=True)"
