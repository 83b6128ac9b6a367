# The results of the Nao chess study with ten people (shared/paper/mbc-social-robots.tex):
# `mmm experiment` reports them beside its own. Format: mmm_toolkit/experiment/published.py.
source: Tables 2-4 of the paper (ten participants, real self-reports)
# Table 4: session-3 means with the model-based controller and the rule-based robot.
session_three:
  goal.quit_game: {mbc: -0.645, rule: -0.491, difference_pct: 7.70, p_value: 0.032}
  goal.skip_puzzle: {mbc: -0.619, rule: -0.441, difference_pct: 8.86, p_value: 0.029}
  emotion.frustrated: {mbc: -0.472, rule: -0.448, difference_pct: 1.17, p_value: 0.827}
  emotion.bored: {mbc: -0.460, rule: -0.140, difference_pct: 15.98, p_value: 0.009}
# Table 2: mean MSE per strategy (conventional, A, B); rows: data set x update frequencies.
mse:
  training, same frequency: [0.063, 0.064, 0.065]
  training, different frequencies: [0.053, 0.053, 0.053]
  test, same frequency: [0.075, 0.075, 0.082]
  test, different frequencies: [0.067, 0.067, 0.067]
# Table 3: % of parameters identified by Algorithm 1 per strategy (conventional, A, B).
identified_pct:
  same frequency: [59.44, 76.94, 80.56]
  different frequencies: [73.61, 96.39, 97.78]
