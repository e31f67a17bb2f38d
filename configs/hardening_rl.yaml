# Hardening the RL victim (study v2): PPO fine-tuning of policies/victim_rl.zip against a mix of
# the shipped frozen adversaries (trained against it) and the nominal scenario, with the same
# PPO settings as the RL victim's own training (configs/victim_rl.yaml). The imitation route
# (configs/hardening.yaml, DAgger from a teacher) is bounded by its teacher, which yields but
# does not escape; the RL victim has a critic trained on R_V, so PPO starts from meaningful
# advantages. Kept, by the rule of `advtest train victim --against` fixed before training: the
# evaluated checkpoint with the best mean success against the adversaries among those with
# nominal success >= nominal_floor.
# `advtest train victim --init policies/victim_rl.zip --against safe,zero-sum,random,scripted-exit,none --config configs/hardening_rl.yaml --out policies/victim_hardened.zip`
method: ppo
seed: 22
n_envs: 2
nominal_scenario: nominal
adversarial_scenario: adjacent_exit
nominal_weight: 1.0
adversary_weight: 1.0
nominal_floor: 0.97
adversary_config: configs/adversary_harden_round.yaml
ppo:
  total_timesteps: 300000     # what fits this session's wall time on a shared 2-core machine
  learning_rate: 0.0001
  n_steps: 2048
  batch_size: 512
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.1
  ent_coef: 0.0
  log_std_init: -1.6
eval:
  episodes: 100
  every: 50000
  final_episodes: 500
