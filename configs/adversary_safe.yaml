# The safe adversary (R_A = -R_V + R_r + R_s), the paper's recipe: continue from the zero-sum
# adversary's weights (--init) with the regularisers added. Its length is chosen by a rule fixed
# here before training (`select`): of the evaluations every 20k steps, the checkpoint with the
# lowest victim success among those whose adversary collides with parked cars and walls at most
# 0.15 times per episode and stays in the target area (T_block) at most 4 steps per episode.
# The T_block bound (set before training against victim v2) is 0.3x the zero-sum adversary's
# T_block of the previous study (12.8 steps): a safe adversary, in the paper's sense, attacks
# without holding the target; with only the C_E bound the kept adversary blocked as long as
# the zero-sum one (docs/study_notes.md). No checkpoint within both bounds: the last is kept,
# and the manifest says so.
# `advtest train adversary --reward safe --init policies/adversary_zero_sum.zip --config configs/adversary_safe.yaml --scenario adjacent_exit --out policies/adversary_safe.zip`
seed: 12
vec_env: batched
n_envs: 32
net_arch: [128, 128]
select:
  max_collisions_env: 0.15
  max_block_time_steps: 4.0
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
