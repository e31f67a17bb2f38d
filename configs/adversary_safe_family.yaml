# The generalist safe adversary (R_A = -R_V + R_r + R_s): the safe recipe (adversary_safe.yaml)
# over the attack family (scenarios/attack_family, each episode's member drawn uniformly),
# continued from the generalist zero-sum adversary's weights (--init), against the study victim.
# Twice the steps of the one-lot recipe, as the generalist zero-sum recipe doubles its one-lot
# one. R_r weighs a contact with the victim 2, as in adversary_safe.yaml (there: why the paper's
# 1 lets a ram net 0 and the adversary keeps ramming; the first generalist, trained with 1,
# rammed in 91.5-99% of the episodes of every member). Kept checkpoint and bounds:
# adversary_safe.yaml's rule, fixed there before training, applied to the generalist zero-sum
# adversary's own 500-episode evaluation (`eval_500` of adversary_zero_sum_family.zip in
# policies/MANIFEST.yaml): of the evaluations every 20k steps (320 episodes each), the lowest
# victim success among those within every bound below; none within them: the last.
# `advtest train adversary --reward safe --init policies/adversary_zero_sum_family.zip --config configs/adversary_safe_family.yaml --victim victim_rl --scenario scenarios/attack_family --out policies/adversary_safe_family.zip`
seed: 13
vec_env: batched
n_envs: 32
net_arch: [128, 128]
safe_reward:
  victim_contact: 2.0
  collision: 1.0
  block: 0.05
select:
  max_collisions_env: 0.2184         # 0.4 x 0.546: zero-sum family eval_500 collisions_env
  max_collisions_all: 0.757          # 0.5 x 1.514: zero-sum family eval_500 collisions_all
  max_block_time_steps: 1.4185       # 0.25 x 5.674: zero-sum family eval_500 block_time_steps
ppo:
  total_timesteps: 400000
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
  episodes: 320
  every: 20000
  final_episodes: 500
