# RL Baselines3 Zoo hyperparameters for RoadRide-v0: the recipe of the shipped SAC policy
# (models/sac/config.json; preset sac-full of roadenv/training/presets.py, trained
# 0.6 M steps with the full observation and the four-wheel road preview, default reward).
# tests/training/test_zoo.py checks every value against those files.
#
#   python -m rl_zoo3.train --algo sac --env RoadRide-v0 --gym-packages roadenv \
#       -conf hyperparams/sac.yml
RoadRide-v0:
  env_kwargs:
    obs_mode: full
    preview_points: 10
    preview_distance: 3.0
    preview_rear: true
  n_envs: 4
  n_timesteps: !!float 6e5
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0, 'clip_reward': 10.0}"
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  learning_starts: 5000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  target_entropy: auto
  use_sde: false
  sde_sample_freq: -1
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU)"
