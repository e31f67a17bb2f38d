# `advtest attack --reward zero-sum`'s recipe: the shipped zero-sum adversary's config
# (configs/adversary_zero_sum.yaml: R_A = -R_V, gSDE, the strongest periodic evaluation kept)
# with settings chosen for throughput, fixed before the comparison that backs them:
# - 512 matches stepped 8 at a time (the same 4096 samples per rollout), split over 2 processes
#   (the same matches and outputs as one process); the wider batch spreads each step's fixed
#   costs (PPO's forward pass, the pipe round trip) over 16x the matches;
# - PPO's update on 2 torch threads: it runs while the env processes wait.
# Measured on this 2-core machine (docs/performance.md): PPO end to end about 1.8x the shipped
# config's rate; over seeds 1-3 at 300k steps the victim's success against the kept adversary
# was 12.6%, 2.3% and 4.2% (1000 episodes each), against 8.9%, 7.6% and 21.2% with the
# shipped config: no loss of sample efficiency at this budget.
seed: 11
vec_env: batched
n_envs: 512
env_processes: 2
torch_threads: 2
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
