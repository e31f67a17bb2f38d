# Zero-sum adversary, stage 2: continues stage 1 with a larger entropy bonus (0.05).
# advtest train adversary --reward zero-sum --config configs/adversary_zero_sum_stage2.yaml \
#   --init policies/adversary_zero_sum_stage1.zip --out policies/adversary_zero_sum.zip
seed: 15
n_envs: 4
net_arch: [128, 128]
ppo:
  total_timesteps: 300000
  learning_rate: 0.0003
  n_steps: 1024
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.05
  log_std_init: -0.5
  checkpoint_every: 50000
eval:
  episodes: 160
  every: 100000
