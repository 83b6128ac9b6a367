# yaml-language-server: $schema=../schemas/mmm-model.schema.json
#
# The chess-puzzle study with a Nao robot: the authors' complete model (configuration DEFAULT)
# as the base, and their other configurations as composable variants (see docs/model-format.md).
mmm: 1
model:
  name: chess_nao
  description: >-
    A person solves lichess puzzles while a Nao robot chooses the next puzzle's difficulty and
    whether to give a reward. The complete model of the first two (training) sessions.
  context: chess
  references:
    - shared/paper/mbc-social-robots.tex (sections 2-4, appendix D)

variables:
  # --- perception: real-life data -----------------------------------------------------------
  input.n_hints:
    concept: Hints received in this puzzle so far
    type: integer
    range: [0, null]
    units: count
    normalize: participant_max
  input.n_wrong_attempts:
    concept: Wrong attempts in this puzzle so far, summed over its moves
    type: integer
    range: [0, null]
    units: count
    normalize: participant_max
  input.puzzle_difficulty:
    concept: Difficulty level of the puzzle
    type: integer
    range: [0, 5]
    normalize: participant_max
  input.proportion_of_moves_revealed:
    concept: Share of the solution's moves revealed by hints
    range: [0, 1]
    normalize: participant_max
    recorded_only: true
  input.time_to_solve:
    concept: Time spent on the puzzle, without the time spent answering questions
    range: [0, null]
    units: s
    normalize: participant_max
  input.nao_helping:
    concept: Nao offers hints in this session
    type: boolean
    recorded_only: true
  input.nao_offering_rewards:
    concept: Nao offers rewards in this session
    type: boolean
    recorded_only: true
  input.reward_given:
    concept: Nao gave a reward after this puzzle
    type: boolean
  input.skipped_puzzle:
    concept: The person skipped this puzzle
    type: boolean

  # --- perception: rationally perceived knowledge -------------------------------------------
  rpk.game_difficulty:
    concept: How difficult the puzzle is, as reasoned from what happened
  rpk.nao_offering_rewards:
    concept: Nao offered a reward (+1) or not (-1)

  # --- cognition ----------------------------------------------------------------------------
  pk.game_difficulty:
    concept: Perceived difficulty of the puzzle, including the bias
  pk.nao_offering_rewards:
    concept: Perceived reward from Nao
  bias.game_difficulty:
    concept: How the current emotions bias the perceived difficulty
  belief.game_difficulty:
    concept: The puzzle is too difficult (+1) or too easy (-1)
    range: [-1, 1]
    measured: true
    question:
      text: "the difficulty of the game is:"
      scale: [0, 10]
      low: too easy
      high: too difficult
  belief.nao_offering_rewards:
    concept: Nao offered a reward (hidden, never asked)
    range: [-1, 1]
    initial: -1
    # Identification resets it as the authors do: +1 after a reward, else -1.
    teacher_forcing: {input: input.reward_given, if_true: 1, if_false: -1}
  goal.quit_game:
    concept: Wants to quit the session
    range: [-1, 1]
    measured: true
    question: {text: quit., scale: [0, 10], low: "no", high: "yes"}
  goal.change_game_difficulty:
    concept: Wants a more difficult (+1) or an easier (-1) game
    range: [-1, 1]
    measured: true
    question:
      text: change the difficulty of the game.
      scale: [0, 10]
      low: easier
      high: more difficult
  goal.get_help:
    concept: Wants to be helped by Nao
    range: [-1, 1]
    measured: true
    question: {text: be helped by Nao., scale: [0, 10], low: "no", high: "yes"}
  goal.skip_puzzle:
    concept: Wants to skip this puzzle
    range: [-1, 1]
    measured: true
    question: {text: skip this puzzle., scale: [0, 10], low: "no", high: "yes"}
  emotion.frustrated:
    concept: Frustrated (+1) or confident (-1)
    range: [-1, 1]
    measured: true
    question: {text: frustrated., scale: [0, 10], low: confident, high: frustrated}
  emotion.bored:
    concept: Bored (+1) or interested (-1)
    range: [-1, 1]
    measured: true
    question: {text: bored., scale: [0, 10], low: interested, high: bored}
  constant.chess_preference:
    concept: Likes playing chess (a general preference)
    value: 1
  constant.self_confident:
    concept: Self-confidence (a personality trait)
    value: 1
  constant.focused:
    concept: Ability to stay focused (a personality trait)
    value: 1

  # --- decision making ----------------------------------------------------------------------
  intention.quit_game: {concept: Intends to quit the session}
  intention.ask_easier_game: {concept: Intends to ask for an easier game}
  intention.ask_harder_game: {concept: Intends to ask for a more difficult game}
  intention.ask_for_help: {concept: Intends to ask Nao for help}
  intention.skip_puzzle: {concept: Intends to skip the puzzle}
  action.quit_game: {concept: Quits the session, observed: {record: quit}}
  action.ask_easier_game: {concept: Asks Nao for an easier game}
  action.ask_harder_game: {concept: Asks Nao for a more difficult game}
  action.ask_for_help:
    concept: Asks Nao for help
    observed: {record: help, at: [mid, timer]}
  action.skip_puzzle:
    concept: Skips the puzzle
    # A skip at a mid-puzzle point ends the puzzle: its end point has skipped_puzzle true.
    observed: {input: input.skipped_puzzle, at: [mid]}

perception:
  # Summed in this order; the authors' exponential form carries a constant +1.
  reasoning:
    rpk.game_difficulty <- input.n_hints:
      family: affine
      slope: {bounds: [0, 2]}
    rpk.game_difficulty <- input.n_wrong_attempts:
      family: exponential
      amplitude: {bounds: [-2, 0]}
      decay: {bounds: [0.1, 10], scale: log10}
      offset: 1
    rpk.game_difficulty <- input.puzzle_difficulty:
      family: affine
      slope: {bounds: [0, 2]}
    rpk.game_difficulty <- input.time_to_solve:
      family: exponential
      amplitude: {bounds: [-2, 0]}
      decay: {bounds: [0.1, 10], scale: log10}
      offset: 1
    rpk.game_difficulty <- input.skipped_puzzle:
      family: boolean
      if_true: {bounds: [0, 1]}
      if_false: {bounds: [-1, 0]}
    rpk.nao_offering_rewards <- input.reward_given:
      family: boolean
      if_true: 1
      if_false: -1

cognition:
  iterations_per_step: 2
  update_order: authors
  self_weights:
    belief: 0
    goal: 0.9
    emotion: 0.9
  default_bounds:
    pk: [0, 1]
    bias: [-1, 1]
    goal: [-0.5, 0.5]
    emotion: [-0.5, 0.5]
  # Sources of each target in the authors' summation order.
  linkages:
    pk.game_difficulty <- rpk.game_difficulty: estimate
    pk.game_difficulty <- bias.game_difficulty: 1
    pk.nao_offering_rewards <- rpk.nao_offering_rewards: 1
    belief.game_difficulty <- pk.game_difficulty: 1
    belief.nao_offering_rewards <- pk.nao_offering_rewards: 1
    bias.game_difficulty <- emotion.frustrated: estimate
    goal.quit_game <- emotion.frustrated: estimate
    goal.quit_game <- emotion.bored: estimate
    goal.quit_game <- belief.game_difficulty: {schedule: sign}
    goal.quit_game <- constant.chess_preference: estimate
    goal.change_game_difficulty <- emotion.frustrated: estimate
    goal.change_game_difficulty <- emotion.bored: estimate
    goal.change_game_difficulty <- belief.game_difficulty: {schedule: sign}
    goal.get_help <- emotion.frustrated: estimate
    goal.get_help <- belief.game_difficulty: {schedule: sign}
    goal.skip_puzzle <- emotion.frustrated: estimate
    goal.skip_puzzle <- belief.game_difficulty: {schedule: sign}
    emotion.frustrated <- constant.self_confident: estimate
    emotion.frustrated <- belief.game_difficulty: {schedule: sign}
    emotion.frustrated <- belief.nao_offering_rewards: {schedule: sign}
    emotion.bored <- belief.nao_offering_rewards: {schedule: sign}
    emotion.bored <- constant.focused: estimate
    emotion.bored <- belief.game_difficulty: {schedule: sign}

decision:
  selection: one_to_one
  intentions:
    intention.quit_game:
      terms: {goal.quit_game: 1}
      threshold: {bounds: [-2, 2], initial: 0.5}
    intention.ask_easier_game:
      terms: {goal.change_game_difficulty: 1}
      comparison: "<"
      threshold: {bounds: [-2, 2], initial: -0.5}
    intention.ask_harder_game:
      terms: {goal.change_game_difficulty: 1}
      threshold: {bounds: [-2, 2], initial: 0.5}
    intention.ask_for_help:
      terms: {goal.get_help: 1}
      threshold: {bounds: [-2, 2], initial: 0.5}
    intention.skip_puzzle:
      terms: {goal.skip_puzzle: 1}
      threshold: {bounds: [-2, 2], initial: 0.5}
  actions:
    action.quit_game: intention.quit_game
    action.ask_easier_game: intention.ask_easier_game
    action.ask_harder_game: intention.ask_harder_game
    action.ask_for_help: intention.ask_for_help
    action.skip_puzzle: intention.skip_puzzle

control:
  # Session 3: decided at the end of every puzzle, 6 difficulties x reward yes/no.
  candidates:
    input.puzzle_difficulty: [0, 1, 2, 3, 4, 5]
    input.reward_given: [false, true]
  episode:
    difficulty: input.puzzle_difficulty
    reward: input.reward_given
  prediction:
    # The authors' synthetic start of the next puzzle, applied twice; time and wrong
    # attempts from the person's regression of their training data on the difficulty.
    start:
      steps: 2
      values: {input.n_hints: 0, input.nao_helping: 1, input.nao_offering_rewards: 1}
      regression:
        inputs: [input.time_to_solve, input.n_wrong_attempts]
        regressor: input.puzzle_difficulty
        kinds: [mid]
    # The end of a predicted puzzle, for look-aheads over several puzzles.
    end:
      values: {input.nao_helping: 1, input.nao_offering_rewards: 1}
      regression:
        inputs: [input.n_hints, input.time_to_solve, input.n_wrong_attempts]
        regressor: input.puzzle_difficulty
        kinds: [end]
  objective:
    clip: [-1, 1]
    terms:
      emotion.frustrated: 1
      emotion.bored: 1
      goal.quit_game: 1
      goal.skip_puzzle: 1
      belief.game_difficulty: {weight: 1, transform: abs}
  constraints:
    - {action: action.quit_game, must_be: inactive, strength: hard}
    - {action: action.skip_puzzle, must_be: inactive, strength: hard}
    - {action: action.ask_easier_game, must_be: inactive, strength: soft}
    - {action: action.ask_harder_game, must_be: inactive, strength: soft}
  # The authors reset their estimate at mid-puzzle questionnaires: puzzle 0, then after at
  # least 3 puzzles or more than 150 s; the hidden reward belief is then set to -1.
  resets:
    at: [mid]
    every_episodes: 3
    every_seconds: 150
    hidden: {belief.nao_offering_rewards: -1}

identification:
  seed: 0
  restarts: 250
  iterations: 120
  horizon: 1

# Priors of the simulated participants (mmm simulate-cohort) and of an optional MAP fit
# (identification.prior_penalty). Signs follow the theory of the paper (sections 2-3): a game
# that feels too easy bores, one that feels too difficult frustrates; boredom and frustration
# make a person want to quit; rewards please. belief.game_difficulty is +1 when too difficult
# and -1 when too easy, so its [neg] piece acts when the game feels too easy. Goals and
# emotions keep 0.9 of their value per iteration (a long-run gain of 10), so magnitudes are a
# tenth of the authors' bounds [-0.5, 0.5].
priors:
  bias.game_difficulty <- emotion.frustrated: {type: normal, parameters: [0.3, 0.15]}
  goal.quit_game <- emotion.frustrated: {type: normal, parameters: [0.04, 0.02]}
  goal.quit_game <- emotion.bored: {type: normal, parameters: [0.05, 0.02]}
  goal.quit_game <- belief.game_difficulty [neg]: {type: normal, parameters: [-0.02, 0.02]}
  goal.quit_game <- belief.game_difficulty [pos]: {type: normal, parameters: [0.02, 0.02]}
  goal.quit_game <- constant.chess_preference: {type: normal, parameters: [-0.03, 0.02]}
  goal.change_game_difficulty <- emotion.frustrated: {type: normal, parameters: [-0.05, 0.02]}
  goal.change_game_difficulty <- emotion.bored: {type: normal, parameters: [0.05, 0.02]}
  goal.change_game_difficulty <- belief.game_difficulty: {type: normal, parameters: [-0.04, 0.02]}
  goal.get_help <- emotion.frustrated: {type: normal, parameters: [0.04, 0.02]}
  goal.get_help <- belief.game_difficulty: {type: normal, parameters: [0.03, 0.02]}
  goal.skip_puzzle <- emotion.frustrated: {type: normal, parameters: [0.04, 0.02]}
  goal.skip_puzzle <- belief.game_difficulty [neg]: {type: normal, parameters: [-0.01, 0.02]}
  goal.skip_puzzle <- belief.game_difficulty [pos]: {type: normal, parameters: [0.04, 0.02]}
  emotion.frustrated <- constant.self_confident: {type: normal, parameters: [-0.02, 0.02]}
  emotion.frustrated <- belief.game_difficulty [neg]: {type: normal, parameters: [0.04, 0.02]}
  emotion.frustrated <- belief.game_difficulty [pos]: {type: normal, parameters: [0.1, 0.03]}
  emotion.frustrated <- belief.nao_offering_rewards: {type: normal, parameters: [-0.02, 0.02]}
  emotion.bored <- belief.nao_offering_rewards: {type: normal, parameters: [-0.02, 0.02]}
  emotion.bored <- constant.focused: {type: normal, parameters: [-0.02, 0.02]}
  emotion.bored <- belief.game_difficulty [neg]: {type: normal, parameters: [-0.1, 0.03]}
  emotion.bored <- belief.game_difficulty [pos]: {type: normal, parameters: [-0.03, 0.02]}

variants:
  simplified:
    description: The model of session 3, without the goals get_help and change_game_difficulty.
    remove: [goal.get_help, goal.change_game_difficulty]
  bias_bored:
    description: Boredom biases the perceived difficulty too.
    add:
      cognition:
        linkages:
          bias.game_difficulty <- emotion.bored: estimate
      # A bored person finds the puzzles easier than they are.
      priors:
        bias.game_difficulty <- emotion.bored: {type: normal, parameters: [-0.3, 0.15]}
  no_scheduled_weights:
    description: One scalar weight per linkage, except bored <- belief.game_difficulty.
    replace:
      cognition:
        linkages:
          goal.quit_game <- belief.game_difficulty: estimate
          goal.change_game_difficulty <- belief.game_difficulty: estimate
          goal.get_help <- belief.game_difficulty: estimate
          goal.skip_puzzle <- belief.game_difficulty: estimate
          emotion.frustrated <- belief.game_difficulty: estimate
          emotion.frustrated <- belief.nao_offering_rewards: estimate
          emotion.bored <- belief.nao_offering_rewards: estimate
  all_scheduled_weights:
    description: Every weight from a belief or an emotion is sign-scheduled.
    replace:
      cognition:
        linkages:
          bias.game_difficulty <- emotion.frustrated: {schedule: sign}
          goal.quit_game <- emotion.frustrated: {schedule: sign}
          goal.quit_game <- emotion.bored: {schedule: sign}
          goal.change_game_difficulty <- emotion.frustrated: {schedule: sign}
          goal.change_game_difficulty <- emotion.bored: {schedule: sign}
          goal.get_help <- emotion.frustrated: {schedule: sign}
          goal.skip_puzzle <- emotion.frustrated: {schedule: sign}
  linear_perception:
    description: A slope instead of each exponential term of rational reasoning.
    replace:
      perception:
        reasoning:
          rpk.game_difficulty <- input.n_wrong_attempts:
            family: affine
            slope: {bounds: [0, 2]}
          rpk.game_difficulty <- input.time_to_solve:
            family: affine
            slope: {bounds: [0, 2]}
  slow:
    description: Goals and emotions keep less of their last value (self weight 0.8).
    replace:
      cognition:
        self_weights:
          goal: 0.8
          emotion: 0.8
