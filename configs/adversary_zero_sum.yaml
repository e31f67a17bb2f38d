# Zero-sum adversary (paper eq. 2, R_A = -R_V) against the frozen shipped victim, stage 1:
# advtest train adversary --reward zero-sum --config configs/adversary_zero_sum.yaml \
#   --out policies/adversary_zero_sum_stage1.zip
# It learns to ram from one of its two starts (nose-in or nose-out) and plateaus there (victim
# success ~47% from 500k to 800k steps); stage 2 (adversary_zero_sum_stage2.yaml) continues it
# with a larger entropy bonus, which unlocks the other start.
seed: 11
n_envs: 4
net_arch: [128, 128]
ppo:
  total_timesteps: 800000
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
