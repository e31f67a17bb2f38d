# PPO hardening rounds (`advtest harden --rounds K --config configs/hardening_rounds_ppo.yaml`):
# each round trains a fresh zero-sum adversary against the current victim with the shipped
# zero-sum adversary's config (configs/adversary_zero_sum.yaml, 300k steps; `advtest attack`'s
# recipe when these rounds ran), then fine-tunes the victim with PPO for 300k steps against
# every round's fresh adversary so far, the shipped safe adversary, random, scripted-exit
# (`also_against`) and unattacked episodes over the whole lot family (weight 4), with the
# shipped hardened victim's PPO settings (configs/hardening_rl_stage3c.yaml), the last
# weights kept. Issue #15 asks whether PPO fine-tuning can do what imitation could not against
# a fresh zero-sum adversary (its bar: >= 70%); the rounds' before/after figures answer it.
# An experiment: nothing ships from it.
# `advtest harden --rounds 2 --victim policies/victim_hardened.zip --config configs/hardening_rounds_ppo.yaml --out runs/harden_ppo`
method: ppo
keep: last
seed: 27
n_envs: 2
nominal_scenario: scenarios/family
adversarial_scenario: adjacent_exit
nominal_weight: 4.0
adversary_weight: 1.0
nominal_floor: 0.97
adversary_config: configs/adversary_zero_sum.yaml
also_against: [safe, random, scripted-exit]
ppo:
  total_timesteps: 300000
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
  episodes: 200
  every: 100000
  final_episodes: 200
