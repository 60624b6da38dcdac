# PPO for logmppi_gym's env ids, in rl-baselines3-zoo's format (see sac.yml).

logmppi_gym/CartPoleSwingUp-v0:
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  env_wrapper:
    - logmppi_gym.envs.rl.RLWrapper: {}
  normalize: true
  n_envs: 4
  n_steps: 1024
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs:
    net_arch: [64, 64]

logmppi_gym/ClutteredNav-v0:
  n_timesteps: !!float 5e5
  policy: 'MlpPolicy'
  env_wrapper:
    - logmppi_gym.envs.rl.RLWrapper:
        beams: 64
  normalize: true
  n_envs: 4
  n_steps: 1024
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs:
    net_arch: [128, 128]
