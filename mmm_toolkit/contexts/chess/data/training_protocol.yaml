# The two training sessions of the Nao chess study (data collection), as the study ran them
# (shared/docs/reference-semantics.md, "Training sessions"; shared/data/README.md §1.4).
# Format: mmm_toolkit/protocol.py.
protocol: 1
name: chess_training
description: >-
  Puzzles in groups of 3 of one difficulty level each; after 18 puzzles the groups repeat, at
  most 30 puzzles a session. Nao gives one reward per group at a random puzzle (none if that
  puzzle is skipped). Questionnaires in the middle and at the end of every puzzle, and after
  every 200 s without one.
episode: puzzle
group_size: 3
max_episodes: 30
after_groups: repeat
rewards:
  per_group: 1
data_points:
  mid: true
  end: true
  timer_seconds: 200
events:
  quit: {action: action.quit_game, at: [mid, end, timer]}
  skip: {action: action.skip_puzzle, at: [mid]}
  help: {action: action.ask_for_help, at: [mid, timer]}
questionnaires:
  # Mid-puzzle, timer and quit sheets ask the 7 states; end sheets add the two requests; the
  # help sheet asks only whether the person wants help.
  mid: {states: measured}
  timer: {states: measured}
  end: {states: measured, actions: [action.ask_easier_game, action.ask_harder_game]}
  quit: {states: measured}
  help: {states: [goal.get_help]}
sessions:
  - session: 1
    groups: [0, 2, 4, 4, 2, 0]
  - session: 2
    groups: [5, 3, 1, 1, 3, 5]
