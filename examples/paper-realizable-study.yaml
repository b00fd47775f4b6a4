# A uavland robustness study file (docs/practice.md, "Robustness studies"): what each trial
# perturbs beyond the scenario's own seeded disturbances. Every key is optional (0 = off).
#   uavland robustness examples/paper-realizable-disturbed.yaml --trials 200 --seed 1 \
#       --study examples/paper-realizable-study.yaml --out study-moderate
uncertainties:
  jitter_uav: 0.2        # m, std per axis of each UAV's initial position
  jitter_platform: 0.2   # m, the same for the platforms
  gain_scale: 0.05       # every gain times its own U(0.95, 1.05)
  radius_scale: 0        # every UAV and platform radius times U(1 - F, 1 + F)
  jitter_target: 0       # m, std of each target's x and y
