# The generalist zero-sum adversary (R_A = -R_V): the zero-sum recipe (adversary_zero_sum.yaml)
# trained over the attack family (scenarios/attack_family: every lot-family member with the
# neighbour next to the target pulling out), each episode's member drawn uniformly, against the
# study victim (victim_rl since study v2). Twice the steps of the one-lot recipe, for seven lots. The rest as there: on the
# rigid-body world (env version 1), with the batched training env (one process, B matches).
# Exploration is gSDE (state-dependent noise resampled every 16 steps, 1.6 s): with per-step
# Gaussian noise on throttle and brake a fresh adversary never left its slot (400k steps). The
# kept checkpoint is chosen by a rule fixed here, before training: the periodic evaluation with
# the lowest victim success (the strongest attack; zero-sum has no safety bound).
# `advtest train adversary --reward zero-sum --config configs/adversary_zero_sum_family.yaml --victim victim_rl --scenario scenarios/attack_family --out policies/adversary_zero_sum_family.zip`
seed: 11
vec_env: batched
n_envs: 32
net_arch: [128, 128]
select: {}                 # no collision bound: the strongest attack
ppo:
  total_timesteps: 600000
  learning_rate: 0.0003
  n_steps: 128              # x 32 matches = 4096 samples per rollout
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
