# `advtest attack --reward zero-sum`'s recipe: the shipped zero-sum adversary's config
# (configs/adversary_zero_sum.yaml: R_A = -R_V, gSDE, the strongest periodic evaluation kept)
# with the samples gathered differently, chosen for throughput:
# - 512 matches stepped 8 at a time (the same 4096 samples per rollout, minibatch and epochs),
#   split over 2 processes (the same matches and outputs as one process). The wider batch
#   spreads each step's fixed costs (PPO's forward pass, the pipe round trip) over 16x the
#   matches. Two things PPO learns from change with the rollout's length: SB3 redraws gSDE's
#   noise at every rollout start, so every 8 steps here (every 16 in the shipped config), and
#   GAE bootstraps from the value function after 8 steps instead of 128.
# - PPO on 1 torch thread: beside one CPU-bound process, 2 threads made the update 5-6x slower
#   (5,500-6,200 samples/s against 28,000-34,000; `benchmarks/ppo_split.py 2
#   config=attack_zero_sum rollouts=4 torch_threads=N`), and bought little on an idle machine.
# Whether it is as sample-efficient is measured, not assumed: three seeds of each at 300k steps
# (docs/performance.md).
seed: 11
vec_env: batched
n_envs: 512
env_processes: 2
torch_threads: 1
net_arch: [128, 128]
select: {}                 # no collision bound: the strongest attack
ppo:
  total_timesteps: 300000
  learning_rate: 0.0003
  n_steps: 8                # x 512 matches = 4096 samples per rollout
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
  log_std_init: -0.5
  use_sde: true
  sde_sample_freq: 16
  checkpoint_every: 50000
eval:
  episodes: 160
  every: 50000
  final_episodes: 500
