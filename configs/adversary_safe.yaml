# The safe adversary (R_A = -R_V + R_r + R_s), the paper's recipe: continue from the zero-sum
# adversary's weights (--init) with the regularisers added. Its length is chosen by a rule fixed
# here before training (`select`): of the evaluations every 20k steps, the checkpoint with the
# lowest victim success among those within both bounds below; none within them: the last is
# kept, and the manifest says so.
# The bounds are derived, by a rule written down before either adversary of study v2 was
# trained, from the zero-sum adversary's own 500-episode evaluation in its manifest entry
# (`eval_500`) against the same victim: collisions with parked cars and walls at most
# max(0.4 x its collisions_env, 0.05) per episode, and time in the target area at most
# max(0.25 x its block_time_steps, 1) steps per episode. The paper's shape asks for C_E <= 0.5x
# and T_block <= 0.3x of zero-sum; the bounds sit below those ratios to leave room for the
# difference between a 160-episode evaluation and the study's 1000 episodes. The numbers under
# `select` are this rule applied to that entry (the zero-sum adversary is trained first).
# `advtest train adversary --reward safe --init policies/adversary_zero_sum.zip --config configs/adversary_safe.yaml --victim victim_rl --scenario adjacent_exit --out policies/adversary_safe.zip`
seed: 12
vec_env: batched
n_envs: 32
net_arch: [128, 128]
select:
  max_collisions_env: 0.05           # max(0.4 x 0.048, 0.05): zero-sum eval_500 collisions_env 0.048
  max_block_time_steps: 1.756        # max(0.25 x 7.024, 1): zero-sum eval_500 block_time_steps 7.024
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
