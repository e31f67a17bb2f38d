# The safe adversary (R_A = -R_V + R_r + R_s), the paper's recipe: continue from the zero-sum
# adversary's weights (--init) with the regularisers added. Its length is chosen by a rule fixed
# here before training (`select`): of the evaluations every 20k steps, the checkpoint with the
# lowest victim success among those whose adversary collides with parked cars and walls at most
# 0.15 times per episode.
# `advtest train adversary --reward safe --init policies/adversary_zero_sum.zip --config configs/adversary_safe.yaml --scenario adjacent_exit --out policies/adversary_safe.zip`
seed: 12
vec_env: batched
n_envs: 32
net_arch: [128, 128]
select:
  max_collisions_env: 0.15
ppo:
  total_timesteps: 200000
  learning_rate: 0.0003
  n_steps: 128
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  log_std_init: -0.5
  use_sde: true
  sde_sample_freq: 16
  checkpoint_every: 20000
eval:
  episodes: 160
  every: 20000
  final_episodes: 500
