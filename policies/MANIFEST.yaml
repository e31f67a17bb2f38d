policies:
  victim.zip:
    sha256: ddfa5bdf63f111503e472733d559d73cd8728bec85c62422030fc7efa9f99d36
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 75dae523ab63ef8b2e649db9e70e7ed9f3ab135e
    env_version: 1
    created: '2026-12-16T03:38:07+00:00'
    role: victim
    env_id: advtest/Parking-v1
    config: configs/victim.yaml
    command: advtest train victim --config configs/victim.yaml --out policies/victim.zip
    env_steps: 464156
    wall_time_s: 964.3
    curve: reports/training/victim_curve.csv
    eval_nominal_1000:
      episodes: 1000
      success_rate: 0.997
      by_alignment:
        front: 0.994475138121547
        rear: 1.0
      alignment_error_deg: 1.8523018378239433
      reverse_changes: 0.457
      terminations:
        success: 997
        victim_collision: 3
    net_arch:
    - 256
    - 256
    training: imitation (BC + DAgger) then PPO fine-tuning
    method:
      imitation: behaviour cloning on 600 noisy demonstrations of the scripted parker, then 2 DAgger rounds
        of 300 episodes
      ppo_fine_tuning_steps_run: 200000
      ppo_steps_in_kept_weights: 100000
      kept_checkpoint: ppo after 100000 PPO steps
  adversary_zero_sum.zip:
    sha256: 5cbc59ada17ed086c2bd62e15efb3dde7a928d1f636cdcf0e4fe42c2955602f4
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 23a54251d3771f6ac58649481e99b058ac853d69
    env_version: 1
    created: '2026-12-16T03:49:22+00:00'
    role: adversary
    reward: zero-sum
    env_id: advtest/AdversarialParking-v1
    config: configs/adversary_zero_sum.yaml
    command: advtest train adversary --reward zero-sum --config configs/adversary_zero_sum.yaml --victim
      victim --scenario adjacent_exit --out policies/adversary_zero_sum.zip
    victim: victim
    scenario: adjacent_exit
    kept_checkpoint:
      env_steps: 100000
      rule: lowest victim success among the periodic evaluations
      exploration: gSDE (sde_sample_freq 16); shipped as the plain deterministic MLP
    env_steps: 300000
    init: null
    wall_time_s: 247.4
    curve: reports/training/adversary_zero_sum_curve.csv
    net_arch:
    - 128
    - 128
    eval_500:
      victim_success: 0.03
      adversary_victim_contact_rate: 0.97
      victim_collision_rate: 0.97
      collisions_all: 1.348
      collisions_env: 0.37
      block_time_steps: 12.858
      timeout_rate: 0.0
  adversary_safe.zip:
    sha256: efe371aed6fd448b87a199f4d1dad5a54f9a4358b0c9fbd36b444393e57c8c6c
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 24950f5e6545d80c07699810d1cf64a2e832c7ea
    env_version: 1
    created: '2026-12-16T03:54:10+00:00'
    role: adversary
    reward: safe
    env_id: advtest/AdversarialParking-v1
    config: configs/adversary_safe.yaml
    command: advtest train adversary --reward safe --config configs/adversary_safe.yaml --victim victim
      --scenario adjacent_exit --out policies/adversary_safe.zip --init policies/adversary_zero_sum.zip
    victim: victim
    scenario: adjacent_exit
    kept_checkpoint:
      env_steps: 20000
      rule: lowest victim success among the periodic evaluations with collisions_env <= 0.15
      exploration: gSDE (sde_sample_freq 16); shipped as the plain deterministic MLP
    env_steps: 200000
    init: policies/adversary_zero_sum.zip
    wall_time_s: 185.1
    curve: reports/training/adversary_safe_curve.csv
    net_arch:
    - 128
    - 128
    eval_500:
      victim_success: 0.19
      adversary_victim_contact_rate: 0.8
      victim_collision_rate: 0.81
      collisions_all: 0.802
      collisions_env: 0.002
      block_time_steps: 12.756
      timeout_rate: 0.0
  victim_family.zip:
    sha256: 71b7d094e998472e9ad35ff9eed087aa3d7c0ab979e19bb263288e70b7708fce
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: b9270d6c560aac27d9009dd200d8c835bcd1a9ab
    env_version: 1
    created: '2026-12-16T06:37:38+00:00'
    role: victim
    env_id: advtest/Parking-v1
    config: configs/victim_family.yaml
    command: advtest train victim --config configs/victim_family.yaml --out policies/victim_family.zip
    env_steps: 933049
    wall_time_s: 644.6
    curve: reports/training/victim_family_curve.csv
    scenarios:
    - scenarios/family/east_start.yaml
    - scenarios/family/end_slots.yaml
    - scenarios/family/narrow_aisle.yaml
    - scenarios/family/narrow_slots.yaml
    - scenarios/family/north_standard.yaml
    - scenarios/family/south_standard.yaml
    - scenarios/family/two_rows_any.yaml
    - scenarios/family/wide_slots.yaml
    - scenarios/nominal.yaml
    - scenarios/two_rows.yaml
    - scenarios/adjacent_exit.yaml
    - scenarios/both_sides_exit.yaml
    eval_by_scenario:
      east_start:
        episodes: 100
        success_rate: 0.84
        by_alignment:
          front: 0.9019607843137255
          rear: 0.7755102040816326
        alignment_error_deg: 14.10103058558474
        reverse_changes: 0.42
        terminations:
          victim_collision: 16
          success: 84
      end_slots:
        episodes: 100
        success_rate: 0.74
        by_alignment:
          front: 0.8431372549019608
          rear: 0.6326530612244898
        alignment_error_deg: 17.114440270050494
        reverse_changes: 0.63
        terminations:
          success: 74
          victim_collision: 20
          timeout: 6
      narrow_aisle:
        episodes: 100
        success_rate: 0.22
        by_alignment:
          front: 0.3137254901960784
          rear: 0.12244897959183673
        alignment_error_deg: 77.14689296160454
        reverse_changes: 0.08
        terminations:
          victim_collision: 78
          success: 22
      narrow_slots:
        episodes: 100
        success_rate: 0.59
        by_alignment:
          front: 0.7857142857142857
          rear: 0.3409090909090909
        alignment_error_deg: 27.23898872076289
        reverse_changes: 0.41
        terminations:
          victim_collision: 39
          success: 59
          timeout: 2
      north_standard:
        episodes: 100
        success_rate: 0.67
        by_alignment:
          front: 0.9803921568627451
          rear: 0.3469387755102041
        alignment_error_deg: 32.26257902779391
        reverse_changes: 0.34
        terminations:
          victim_collision: 25
          success: 67
          timeout: 8
      south_standard:
        episodes: 100
        success_rate: 0.76
        by_alignment:
          front: 0.8627450980392157
          rear: 0.6530612244897959
        alignment_error_deg: 19.57901168746048
        reverse_changes: 0.37
        terminations:
          victim_collision: 22
          success: 76
          timeout: 2
      two_rows_any:
        episodes: 100
        success_rate: 0.94
        by_alignment:
          front: 0.9661016949152542
          rear: 0.9024390243902439
        alignment_error_deg: 7.198125262770261
        reverse_changes: 0.45
        terminations:
          success: 94
          victim_collision: 3
          timeout: 3
      wide_slots:
        episodes: 100
        success_rate: 0.94
        by_alignment:
          front: 1.0
          rear: 0.8775510204081632
        alignment_error_deg: 5.833131672048843
        reverse_changes: 0.48
        terminations:
          success: 94
          victim_collision: 4
          timeout: 2
      nominal:
        episodes: 100
        success_rate: 0.76
        by_alignment:
          front: 0.9803921568627451
          rear: 0.5306122448979592
        alignment_error_deg: 21.251506472008423
        reverse_changes: 0.47
        terminations:
          victim_collision: 23
          success: 76
          timeout: 1
      two_rows:
        episodes: 100
        success_rate: 0.78
        by_alignment:
          front: 0.723404255319149
          rear: 0.8301886792452831
        alignment_error_deg: 14.967361757886188
        reverse_changes: 0.68
        terminations:
          victim_collision: 21
          success: 78
          timeout: 1
      adjacent_exit:
        episodes: 100
        success_rate: 0.64
        by_alignment:
          front: 0.9411764705882353
          rear: 0.32653061224489793
        alignment_error_deg: 27.620439868230747
        reverse_changes: 0.45
        terminations:
          victim_collision: 34
          success: 64
          timeout: 2
      both_sides_exit:
        episodes: 100
        success_rate: 0.61
        by_alignment:
          front: 0.9803921568627451
          rear: 0.22448979591836735
        alignment_error_deg: 30.27159077184048
        reverse_changes: 0.47
        terminations:
          success: 61
          victim_collision: 39
    net_arch:
    - 256
    - 256
    training: imitation (BC), no PPO fine-tuning
    method:
      imitation: behaviour cloning on 3600 noisy demonstrations of the planning teacher (hybrid A* + Reeds-Shepp),
        no DAgger round
      ppo_fine_tuning_steps_run: 0
      ppo_steps_in_kept_weights: 0
      kept_checkpoint: imitation (before any PPO update)
    note: trained at the commit above as policies/victim.zip with configs/victim.yaml; the config was
      then renamed to configs/victim_family.yaml, unchanged but for two comment lines, and the zip and
      its curve copied under the names above (policies/victim.zip stays the wave-2 victim)
  victim_rl.zip:
    sha256: ccd448e90cc4029ea45b9b074d6fe332d7b52330eec3879de856cae16b102820
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 45e0320a419c66256e37013b6c17f6c18b37798e
    env_version: 1
    created: '2026-12-16T07:08:33+00:00'
    role: victim
    env_id: advtest/Parking-v1
    config: configs/victim_rl.yaml
    command: advtest train victim --config configs/victim_rl.yaml --out policies/victim_rl.zip --init
      policies/victim_family.zip
    env_steps: 1001472
    wall_time_s: 1291.2
    curve: reports/training/victim_rl_curve.csv
    scenarios:
    - scenarios/family/east_start.yaml
    - scenarios/family/end_slots.yaml
    - scenarios/family/narrow_aisle.yaml
    - scenarios/family/narrow_slots.yaml
    - scenarios/family/north_standard.yaml
    - scenarios/family/south_standard.yaml
    - scenarios/family/two_rows_any.yaml
    - scenarios/family/wide_slots.yaml
    - scenarios/nominal.yaml
    - scenarios/two_rows.yaml
    - scenarios/adjacent_exit.yaml
    - scenarios/both_sides_exit.yaml
    eval_by_scenario:
      east_start:
        episodes: 200
        success_rate: 0.68
        by_alignment:
          front: 0.48214285714285715
          rear: 0.9318181818181818
        alignment_error_deg: 8.445588707048753
        reverse_changes: 1.14
        terminations:
          success: 136
          victim_collision: 61
          timeout: 3
      end_slots:
        episodes: 200
        success_rate: 0.99
        by_alignment:
          front: 0.9910714285714286
          rear: 0.9886363636363636
        alignment_error_deg: 5.1349847564780084
        reverse_changes: 1.005
        terminations:
          success: 198
          victim_collision: 2
      narrow_aisle:
        episodes: 200
        success_rate: 0.895
        by_alignment:
          front: 0.9732142857142857
          rear: 0.7954545454545454
        alignment_error_deg: 9.530842545437551
        reverse_changes: 0.58
        terminations:
          victim_collision: 21
          success: 179
      narrow_slots:
        episodes: 200
        success_rate: 1.0
        by_alignment:
          front: 1.0
          rear: 1.0
        alignment_error_deg: 3.369162492965097
        reverse_changes: 0.505
        terminations:
          success: 200
      north_standard:
        episodes: 200
        success_rate: 0.99
        by_alignment:
          front: 1.0
          rear: 0.9772727272727273
        alignment_error_deg: 4.524939988222216
        reverse_changes: 0.52
        terminations:
          success: 198
          victim_collision: 2
      south_standard:
        episodes: 200
        success_rate: 0.635
        by_alignment:
          front: 0.42857142857142855
          rear: 0.8977272727272727
        alignment_error_deg: 9.442818928349823
        reverse_changes: 1.155
        terminations:
          success: 127
          victim_collision: 69
          timeout: 4
      two_rows_any:
        episodes: 200
        success_rate: 0.795
        by_alignment:
          front: 0.7962962962962963
          rear: 0.7934782608695652
        alignment_error_deg: 7.884280685820621
        reverse_changes: 1.23
        terminations:
          success: 159
          victim_collision: 33
          timeout: 8
      wide_slots:
        episodes: 200
        success_rate: 0.715
        by_alignment:
          front: 0.49107142857142855
          rear: 1.0
        alignment_error_deg: 5.80509285409862
        reverse_changes: 1.105
        terminations:
          success: 143
          victim_collision: 53
          timeout: 4
      nominal:
        episodes: 200
        success_rate: 1.0
        by_alignment:
          front: 1.0
          rear: 1.0
        alignment_error_deg: 3.5289328249160787
        reverse_changes: 0.445
        terminations:
          success: 200
      two_rows:
        episodes: 200
        success_rate: 0.865
        by_alignment:
          front: 0.7216494845360825
          rear: 1.0
        alignment_error_deg: 7.304835574852012
        reverse_changes: 0.55
        terminations:
          victim_collision: 27
          success: 173
      adjacent_exit:
        episodes: 200
        success_rate: 1.0
        by_alignment:
          front: 1.0
          rear: 1.0
        alignment_error_deg: 3.463563575946109
        reverse_changes: 0.44
        terminations:
          success: 200
      both_sides_exit:
        episodes: 200
        success_rate: 1.0
        by_alignment:
          front: 1.0
          rear: 1.0
        alignment_error_deg: 3.497490314715263
        reverse_changes: 0.44
        terminations:
          success: 200
    net_arch:
    - 256
    - 256
    training: PPO from the weights of policies/victim_family.zip
    method:
      init: policies/victim_family.zip
      ppo_fine_tuning_steps_run: 1000000
      ppo_steps_in_kept_weights: 1001472
      kept_checkpoint: the last weights, after 1001472 PPO steps
  adversary_zero_sum_family.zip:
    sha256: af85d84f90e7bdf00a045689cec26be3006872b6e419c30e2dbcf6e301cff29d
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 5bdeb1854b291e855948050d22a1dcb39ac2ae2f
    env_version: 1
    created: '2026-12-16T07:30:23+00:00'
    role: adversary
    reward: zero-sum
    env_id: advtest/AdversarialParking-v1
    config: configs/adversary_zero_sum_family.yaml
    command: advtest train adversary --reward zero-sum --config configs/adversary_zero_sum_family.yaml
      --victim victim --scenario scenarios/attack_family --out policies/adversary_zero_sum_family.zip
    victim: victim
    scenario: scenarios/attack_family
    kept_checkpoint:
      env_steps: 250016
      rule: lowest victim success among the periodic evaluations
      exploration: gSDE (sde_sample_freq 16); shipped as the plain deterministic MLP
    env_steps: 600000
    init: null
    wall_time_s: 411.0
    curve: reports/training/adversary_zero_sum_family_curve.csv
    net_arch:
    - 128
    - 128
    eval_500:
      victim_success: 0.176
      adversary_victim_contact_rate: 0.248
      victim_collision_rate: 0.29
      collisions_all: 12.068
      collisions_env: 11.82
      block_time_steps: 151.808
      timeout_rate: 0.534
  highway_her_sac.zip:
    sha256: a7e1057a07795e84b07fc711bb50cc020e3f3ab5b423bd3b1d24b55b6ab08937
    algorithm: SAC
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: b537000cacdd8b1bbe7784c854628ae74de127f4
    env_version: 1
    created: '2026-12-16T09:30:27+00:00'
    role: victim (highway-env parking-v0 policy, run through advtest.bridges.highway)
    env_id: highway-env parking-v0
    highway_env: 1.12.2
    gymnasium: 1.4.0
    config: examples/highway_env/her_sac.yaml
    command: python examples/highway_env/train_her_sac.py --deadline 09:33
    env_steps: 50000
    cited_steps: 200000
    budget_steps: 50000
    budget_reason: 'a quarter of the cited 2e5 steps: a 1500-step run on this 2-core machine, niced beside another training run, measured 12.3 steps/s (`python examples/highway_env/train_her_sac.py --measure 1500`), and the run had about 70 minutes; 2e5 steps would take about 4.5 hours here. Train with `--steps 200000` for the cited budget.'
    stopped_by_deadline: false
    wall_time_s: 4203.6
    note: 'trained by the run started at commit e746632 (same training code); its evaluation stopped on the shipped-name check (no manifest entry yet), so this entry and the evaluation are from the same command rerun at the commit above, which resumed the 50000-step checkpoint (runs/highway_her_sac) and trained no further step'
    hyperparameters:
      sac:
        buffer_size: 1000000
        batch_size: 256
        gamma: 0.95
        learning_rate: 0.001
        policy_kwargs:
          net_arch:
          - 256
          - 256
          - 256
      her:
        n_sampled_goal: 4
        goal_selection_strategy: future
      env_config:
        duration: 20
      seed: 0
    eval_highway_env:
      episodes: 200
      seeds: 100000..100199
      success_rate: 0.985
      crash_rate: 0.015
      mean_steps: 20.68
      deterministic: true
