# RL Baselines3 Zoo hyperparameters for RoadRide-v0 with TQC (sb3-contrib): the shipped
# SAC recipe (hyperparams/sac.yml, models/sac/config.json) with TQC's own defaults for the
# distributional critics (2 critics of 25 quantiles, the top 2 of each dropped). No TQC
# policy is shipped: this recipe has not been trained to the end here.
#
#   python -m rl_zoo3.train --algo tqc --env RoadRide-v0 --gym-packages roadenv \
#       -conf hyperparams/tqc.yml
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
  top_quantiles_to_drop_per_net: 2
  use_sde: false
  sde_sample_freq: -1
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, n_quantiles=25, n_critics=2)"
