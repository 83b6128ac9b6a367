# Session 3 of the Nao chess study, the controlled one (shared/docs/reference-semantics.md,
# "The controller in session 3"), for `mmm control`. Every controller plays 35 minutes: no
# new puzzle starts after that. Format: mmm_toolkit/control/session.py (ControlSessionFile).
session: 3
max_seconds: 2100
max_episodes: 100
# The authors' rule-based robot: the difficulty changes every 350 s in this order, and each
# puzzle is rewarded with probability 1/3 (a seeded draw at its end).
rule_based:
  difficulty_order: [5, 3, 1, 0, 2, 4]
  seconds_per_level: 350
  reward_probability: 0.3333333333333333
# `--controller protocol`: the plan of this session of the training protocol.
protocol_session: 1
