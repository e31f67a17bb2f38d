# Ablation: a safe adversary trained from scratch (no zero-sum warm start).
# advtest train adversary --reward safe --config configs/adversary_safe_scratch.yaml --out policies/adversary_safe_scratch.zip
seed: 13
n_envs: 4
net_arch: [128, 128]
ppo:
  total_timesteps: 600000
  learning_rate: 0.0003
  n_steps: 1024
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
  log_std_init: -0.5
  checkpoint_every: 50000
eval:
  episodes: 160
  every: 100000
