# Zero-sum adversary (paper eq. 2, R_A = -R_V) against the frozen shipped victim.
# advtest train adversary --reward zero-sum --out policies/adversary_zero_sum.zip
# The entropy bonus matters: without it (an earlier run) PPO learned to pull out only when parked
# nose-out and never learned to reverse out of a nose-in start.
seed: 11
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
