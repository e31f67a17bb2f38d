# `advtest attack --reward safe`'s recipe: the shipped safe adversary's config
# (configs/adversary_safe.yaml: R_A = -R_V + R_r + R_s continued from the zero-sum attack of the
# same victim, scenario and seed, R_r's victim-contact weight 2, the `select` rule and bounds
# fixed there before training, the comments there say why) with its samples gathered as in the
# zero-sum recipe (configs/attack_zero_sum.yaml): 512 matches stepped 8 at a time over 2
# processes instead of 32 x 128 in one (the same 4096 samples per rollout, minibatch, epochs
# and rule), PPO on 1 torch thread. The same two things change as there: SB3 redraws gSDE's
# noise every 8 steps (every 16 in the shipped config) and GAE bootstraps after 8 steps instead
# of 128. With 2 processes the periodic evaluations (320 episodes every 10k steps) are played by
# the env's two worker processes too.
# Measured against the shipped config before it was made the default, three seeds each
# (docs/performance.md): victim success 50.5/56.9/54.7% against 50.5/70.2/77.3% over 1000
# episodes, every kept checkpoint chosen by the same rule, and about 1.6x less wall time.
seed: 12
vec_env: batched
n_envs: 512
env_processes: 2
torch_threads: 1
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
  n_steps: 8                 # x 512 matches = 4096 samples per rollout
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
