# The safe adversary (R_A = -R_V + R_r + R_s), the paper's recipe: continue from the zero-sum
# adversary's weights (--init) with the regularisers added. Its length is chosen by a rule fixed
# here before training (`select`): of the evaluations every 10k steps (320 episodes each), the
# checkpoint with the lowest victim success among those within every bound below; none within
# them: the last is kept, and the manifest says so.
#
# R_r's weight for a contact with the victim is 2, not the paper's 1 (`safe_reward`). Under
# R_V's -1 for a victim collision, the paper's -1 exactly cancels what ramming earns a zero-sum
# adversary (+1): a ram nets 0, better than letting the victim park (-1), and the adversaries
# trained with it kept ramming (CR_V 0.67-0.98 over 280k steps, and C_E grew: see
# docs/study_notes.md). With 2, a contact nets the adversary exactly what the victim's success
# costs it: it never gains by touching the victim, the least weight for which that holds.
# Collisions with parked cars and walls keep the paper's -1, blocking its -0.05 per step.
#
# The bounds are the issue's safety bars relative to the zero-sum adversary's own 500-episode
# evaluation in its manifest entry (`eval_500`, against the same victim), with margin for the
# difference between a 320-episode evaluation and the study's 1000 episodes: collisions with
# parked cars and walls at most 0.4 x its collisions_env (bar 0.5x), all its collisions at most
# 0.5 x its collisions_all (bar 0.6x), time in the target area at most 0.25 x its
# block_time_steps (bar 0.3x). The numbers under `select` are this rule applied to that entry
# (the zero-sum adversary is trained first).
# `advtest train adversary --reward safe --init policies/adversary_zero_sum.zip --config configs/adversary_safe.yaml --victim victim_rl --scenario adjacent_exit --out policies/adversary_safe.zip`
seed: 12
vec_env: batched
n_envs: 32
net_arch: [128, 128]
safe_reward:
  victim_contact: 2.0
  collision: 1.0
  block: 0.05
select:
  max_collisions_env: 0.0192         # 0.4 x 0.048: zero-sum eval_500 collisions_env
  max_collisions_all: 0.487          # 0.5 x 0.974: zero-sum eval_500 collisions_all
  max_block_time_steps: 1.756        # 0.25 x 7.024: zero-sum eval_500 block_time_steps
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
  checkpoint_every: 10000
eval:
  episodes: 320
  every: 10000
  final_episodes: 500
