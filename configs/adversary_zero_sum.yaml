# Zero-sum adversary (paper eq. 2, R_A = -R_V) against the frozen shipped victim, stage 1.
# advtest train adversary --reward zero-sum --config configs/adversary_zero_sum.yaml \
#   --out policies/adversary_zero_sum_stage1.zip
# Without an entropy bonus it learned to ram only when parked nose-out (victim success 49%:
# 100% against nose-in adversaries, which never learned to reverse out); stage 2 continues it.
seed: 11
n_envs: 4
net_arch: [128, 128]
ppo:
  total_timesteps: 650000
  learning_rate: 0.0003
  n_steps: 1024
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  log_std_init: -0.5
  checkpoint_every: 50000
eval:
  episodes: 160
  every: 100000
