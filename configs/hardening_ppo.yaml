# Victim hardening: PPO fine-tuning of the shipped victim against a mix of frozen adversaries
# and the nominal scenario (weights below), keeping nominal success >= nominal_floor.
# (A first run with learning rate 5e-5, clip 0.1 and log-std -1.6 did not move the victim at all
# in 300k steps: success against safe stayed 54% at every evaluation.)
# Kept as the record of what did not work (success against safe stayed 52-55%); the shipped
# hardened victim comes from configs/hardening.yaml (DAgger).
# advtest train victim --init policies/victim.zip --against safe,zero-sum,none --config configs/hardening_ppo.yaml --out runs/victim_hardened_ppo.zip
method: ppo
seed: 21
n_envs: 4
nominal_scenario: nominal
adversarial_scenario: adjacent_exit
nominal_weight: 1.0
adversary_weight: 1.0
nominal_floor: 0.95
adversary_config: configs/adversary_harden_round.yaml
ppo:
  total_timesteps: 400000
  learning_rate: 0.0003
  n_steps: 1024
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  log_std_init: -1.0
eval:
  episodes: 100
  every: 50000
