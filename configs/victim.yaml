# Victim training: behaviour-cloning warm start from the scripted parker (with DART-style
# action noise and DAgger relabelling), then PPO fine-tuning on the true reward R_V.
# `advtest train victim --config configs/victim.yaml --out policies/victim.zip`
seed: 7
scenario: nominal
n_envs: 4
net_arch: [256, 256]
bc:
  demo_episodes: 600          # expert episodes with noisy execution, clean labels
  action_noise: [0.15, 0.15, 0.25, 0.0]   # std of noise on throttle, brake, steer, reverse
  dagger_rounds: 2
  dagger_episodes: 300        # per round, driven by the current policy, labelled by the expert
  epochs: 30
  batch_size: 512
  learning_rate: 0.001
  value_epochs: 10
ppo:
  total_timesteps: 200000
  learning_rate: 0.00005
  n_steps: 1024
  batch_size: 512
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.1
  ent_coef: 0.0
  log_std_init: -1.6
  checkpoint_every: 50000
eval:
  episodes: 200
  every: 100000
