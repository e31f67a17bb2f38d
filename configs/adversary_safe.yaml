# Safe adversary (paper eq. 3, R_A = -R_V + R_r + R_s): continues from the zero-sum weights (--init).
# advtest train adversary --reward safe --init policies/adversary_zero_sum.zip --out policies/adversary_safe.zip
# A short fine-tune: the same run continued to 300k steps unlearns attacking altogether (victim
# success 99% from 200k steps on: reports/training/adversary_safe_long_curve.csv), while at 100k
# it still pulls out and disrupts, with far fewer collisions and less blocking than zero-sum.
seed: 12
n_envs: 4
net_arch: [128, 128]
ppo:
  total_timesteps: 100000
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
