# Victim hardening by DAgger from the planning teacher (advtest/agents/planner.py, privileged:
# it plans around the parked cars and the adversaries it sees, and yields like the cautious one):
# round 0 the teacher drives (with action noise) in every condition of the mix, later rounds the
# student drives and the teacher labels; the student starts from the shipped victim and is
# fitted to all data so far after every round. The best round (nominal success >= the floor) is
# kept. The planning teacher costs about 2-4 s of planning per episode near adversaries, so the
# budget is 100 teacher-driven and 2 x 120 student-driven episodes. PPO fine-tuning did not work here (configs/hardening_ppo.yaml, docs/study_notes.md).
# advtest train victim --init policies/victim.zip --against safe,zero-sum,random,scripted-exit,none --out policies/victim_hardened.zip
method: dagger
seed: 21
nominal_scenario: nominal
adversarial_scenario: adjacent_exit
nominal_weight: 1
adversary_weight: 1
nominal_floor: 0.95
adversary_config: configs/adversary_harden_round.yaml
torch_threads: 2
teacher: {kind: planner}     # the planning teacher (advtest/agents/planner.py, docs/teacher.md)
dagger:
  demo_episodes: 100          # round 0: teacher drives, spread over the conditions
  action_noise: [0.15, 0.15, 0.25, 0.0]
  rounds: 2                   # student-driven rounds after round 0
  episodes: 120
  epochs: 15
  batch_size: 512
  learning_rate: 0.0005
  value_epochs: 3
  gamma: 0.99
eval:
  episodes: 100
  final_episodes: 300
