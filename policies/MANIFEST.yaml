policies:
  victim.zip:
    sha256: 6bfc4be5690966561cb1bb2cbfb7c48f4cbceaafaffea91decd5ef9e7fd527b9
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 2966fb8cc0be86a0aa5b5ca39e79a3989cd0963c-dirty
    created: '2026-12-13T20:09:50+00:00'
    role: victim
    env_id: advtest/Parking-v0
    config: configs/victim.yaml
    command: advtest train victim --config configs/victim.yaml --out policies/victim.zip
    env_steps: 464405
    wall_time_s: 547.6
    curve: reports/training/victim_curve.csv
    eval_nominal_1000:
      success_rate: 0.997
      by_alignment:
        front: 0.994475138121547
        rear: 1.0
      alignment_error_deg: 1.7725894893748222
      reverse_changes: 0.457
      terminations:
        success: 997
        victim_collision: 3
    net_arch:
    - 256
    - 256
