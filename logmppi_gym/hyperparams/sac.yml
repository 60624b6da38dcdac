# SAC for logmppi_gym's env ids, in rl-baselines3-zoo's format: `logmppi-gym train` reads it,
# and so does `python -m rl_zoo3.train --algo sac --env ID --gym-packages logmppi_gym
# --conf-file <this file>`. The env wrapper gives the RL observation and [-1, 1] actions
# (logmppi_gym/envs/rl.py). Budgets are sized for a 2-core CPU, not tuned to convergence.

logmppi_gym/CartPoleSwingUp-v0:
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  env_wrapper:
    - logmppi_gym.envs.rl.RLWrapper: {}
  normalize: true
  learning_rate: !!float 7.3e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.98
  tau: 0.02
  train_freq: 8
  gradient_steps: 8
  ent_coef: 'auto'
  policy_kwargs:
    net_arch: [256, 256]

logmppi_gym/ClutteredNav-v0:
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  env_wrapper:
    - logmppi_gym.envs.rl.RLWrapper:
        beams: 64
  normalize: true
  learning_rate: !!float 3e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.99
  tau: 0.005
  train_freq: 8
  gradient_steps: 8
  ent_coef: 'auto'
  policy_kwargs:
    net_arch: [256, 256]

logmppi_gym/PedestrianCorridor-v0:
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  env_wrapper:
    - logmppi_gym.envs.rl.RLWrapper:
        beams: 64
  normalize: true
  learning_rate: !!float 3e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.99
  tau: 0.005
  train_freq: 8
  gradient_steps: 8
  ent_coef: 'auto'
  policy_kwargs:
    net_arch: [256, 256]
