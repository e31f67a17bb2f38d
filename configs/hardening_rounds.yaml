# One round of `advtest harden --rounds K`: a fresh zero-sum adversary (adversary_config) is
# trained against the current victim, then the victim is fine-tuned by DAgger from the cautious
# teacher against that adversary and the nominal scenario (see configs/hardening.yaml). The
# student drives from the first round (demo_episodes: 0): meant for a victim that already yields,
# the published run starts from the shipped hardened victim:
# advtest harden --rounds 2 --victim policies/victim_hardened.zip
method: dagger
seed: 41
nominal_scenario: nominal
adversarial_scenario: adjacent_exit
nominal_weight: 1
adversary_weight: 1
nominal_floor: 0.95
adversary_config: configs/adversary_harden_round.yaml
torch_threads: 2
teacher: {creep_m_s: 0.5, band_m: 10.5, settle_s: 0.5, intrusion_m: 0.2}
dagger:
  demo_episodes: 0
  action_noise: [0.15, 0.15, 0.25, 0.0]
  rounds: 3
  episodes: 300
  epochs: 10
  batch_size: 512
  learning_rate: 0.0003
  value_epochs: 2
  gamma: 0.99
eval:
  episodes: 100
  final_episodes: 200
