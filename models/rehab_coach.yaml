# yaml-language-server: $schema=../schemas/mmm-model.schema.json
#
# A robot coaching a patient through rehabilitation exercises: a context written only in YAML.
# The environment section declares the simulated patient's performance, the training protocol
# and the controlled session, so no Python plug-in is needed (docs/environment.md,
# docs/tutorial.md).
mmm: 1
model:
  name: rehab_coach
  description: >-
    A patient does sets of rehabilitation exercises while a robot coach chooses the next set's
    intensity and whether to encourage the patient after a set. Too hard a set brings pain,
    pauses and few repetitions, and discourages; too easy a set bores.
  context: rehab

variables:
  # --- perception: real-life data -----------------------------------------------------------
  input.exercise_intensity:
    concept: Intensity level of the set (resistance, tempo)
    type: integer
    range: [0, 4]
    normalize: participant_max
  input.repetitions:
    concept: Repetitions done in this set so far
    type: integer
    range: [0, null]
    units: count
    normalize: participant_max
  input.pauses:
    concept: Pauses taken in this set so far
    type: integer
    range: [0, null]
    units: count
    normalize: participant_max
  input.reported_pain:
    concept: Pain the patient reports now
    type: integer
    range: [0, 10]
    normalize: {divide_by: 10}
  input.set_seconds:
    concept: Time since the set began
    range: [0, null]
    units: s
    recorded_only: true
  input.encouragement_given:
    concept: The robot encouraged the patient after this set
    type: boolean
  input.set_stopped:
    concept: The patient stopped this set early to rest
    type: boolean

  # --- perception: rationally perceived knowledge -------------------------------------------
  rpk.exercise_difficulty:
    concept: How hard the set is, as reasoned from what happened
  rpk.encouragement:
    concept: The robot encouraged (+1) or not (-1)

  # --- cognition ----------------------------------------------------------------------------
  pk.exercise_difficulty:
    concept: Perceived difficulty of the set, including the bias
  pk.encouragement:
    concept: Perceived encouragement from the robot
  bias.exercise_difficulty:
    concept: How discouragement biases the perceived difficulty
  belief.exercise_difficulty:
    concept: The exercises are too hard (+1) or too easy (-1)
    range: [-1, 1]
    measured: true
    question: {text: "the exercises are:", scale: [0, 10], low: too easy, high: too hard}
  belief.encouraged:
    concept: The robot encouraged me (hidden, never asked)
    range: [-1, 1]
    initial: -1
    teacher_forcing: {input: input.encouragement_given, if_true: 1, if_false: -1}
  goal.stop_session:
    concept: Wants to stop the session
    range: [-1, 1]
    measured: true
    question: {text: stop the session., scale: [0, 10], low: "no", high: "yes"}
  goal.rest:
    concept: Wants to stop this set and rest
    range: [-1, 1]
    measured: true
    question: {text: stop this set and rest., scale: [0, 10], low: "no", high: "yes"}
  emotion.discouraged:
    concept: Discouraged (+1) or confident (-1)
    range: [-1, 1]
    measured: true
    question: {text: discouraged., scale: [0, 10], low: confident, high: discouraged}
  emotion.bored:
    concept: Bored (+1) or engaged (-1)
    range: [-1, 1]
    measured: true
    question: {text: bored., scale: [0, 10], low: engaged, high: bored}
  constant.motivation:
    concept: Wants to recover (a general motivation)
    value: 1
  constant.self_efficacy:
    concept: Trusts their own body (a personality trait)
    value: 1

  # --- decision making ----------------------------------------------------------------------
  intention.stop_session: {concept: Intends to stop the session}
  intention.rest: {concept: Intends to stop the set and rest}
  action.stop_session: {concept: Stops the session, observed: {record: quit}}
  action.rest:
    concept: Stops the set early to rest
    observed: {input: input.set_stopped, at: [mid]}

perception:
  reasoning:
    rpk.exercise_difficulty <- input.exercise_intensity:
      family: affine
      slope: {bounds: [0, 2]}
    rpk.exercise_difficulty <- input.repetitions:
      family: affine
      slope: {bounds: [-2, 0]}
    rpk.exercise_difficulty <- input.pauses:
      family: affine
      slope: {bounds: [0, 2]}
    rpk.exercise_difficulty <- input.reported_pain:
      family: affine
      slope: {bounds: [0, 2]}
    rpk.exercise_difficulty <- input.set_stopped:
      family: boolean
      if_true: {bounds: [0, 1]}
      if_false: {bounds: [-1, 0]}
    rpk.encouragement <- input.encouragement_given:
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
  linkages:
    pk.exercise_difficulty <- rpk.exercise_difficulty: estimate
    pk.exercise_difficulty <- bias.exercise_difficulty: 1
    pk.encouragement <- rpk.encouragement: 1
    belief.exercise_difficulty <- pk.exercise_difficulty: 1
    belief.encouraged <- pk.encouragement: 1
    bias.exercise_difficulty <- emotion.discouraged: estimate
    goal.stop_session <- emotion.discouraged: estimate
    goal.stop_session <- emotion.bored: estimate
    goal.stop_session <- belief.exercise_difficulty: {schedule: sign}
    goal.stop_session <- constant.motivation: estimate
    goal.rest <- emotion.discouraged: estimate
    goal.rest <- belief.exercise_difficulty: {schedule: sign}
    emotion.discouraged <- constant.self_efficacy: estimate
    emotion.discouraged <- belief.exercise_difficulty: {schedule: sign}
    emotion.discouraged <- belief.encouraged: {schedule: sign}
    emotion.bored <- belief.encouraged: {schedule: sign}
    emotion.bored <- belief.exercise_difficulty: {schedule: sign}

decision:
  selection: one_to_one
  intentions:
    intention.stop_session:
      terms: {goal.stop_session: 1}
      threshold: {bounds: [-2, 2], initial: 0.5}
    intention.rest:
      terms: {goal.rest: 1}
      threshold: {bounds: [-2, 2], initial: 0.5}
  actions:
    action.stop_session: intention.stop_session
    action.rest: intention.rest

control:
  # Session 3: decided at the end of every set, 5 intensities x encouragement yes/no.
  candidates:
    input.exercise_intensity: [0, 1, 2, 3, 4]
    input.encouragement_given: [false, true]
  episode:
    difficulty: input.exercise_intensity
    reward: input.encouragement_given
  prediction:
    # The next set's mid point and end point, from the patient's own training data.
    start:
      steps: 2
      regression:
        inputs: [input.repetitions, input.pauses, input.reported_pain]
        regressor: input.exercise_intensity
        kinds: [mid]
    end:
      regression:
        inputs: [input.repetitions, input.pauses, input.reported_pain]
        regressor: input.exercise_intensity
        kinds: [end]
  objective:
    clip: [-1, 1]
    terms:
      emotion.discouraged: 1
      emotion.bored: 1
      goal.stop_session: 1
      goal.rest: 1
      belief.exercise_difficulty: {weight: 1, transform: abs}
  constraints:
    - {action: action.stop_session, must_be: inactive, strength: hard}
    - {action: action.rest, must_be: inactive, strength: hard}
  resets:
    at: [mid]
    every_episodes: 3
    every_seconds: 150
    hidden: {belief.encouraged: -1}

identification:
  seed: 0
  restarts: 100
  iterations: 100
  horizon: 1

# The simulated patient (mmm simulate-cohort, mmm control --truth) and the sessions they go
# through, as data. Expressions: exp/linear in the set's intensity and the true states.
environment:
  protocol:
    protocol: 1
    name: rehab_training
    description: >-
      Sets of exercises in pairs of one intensity; at most 12 sets a session. The robot
      encourages the patient after one set of each pair, at random (not after a stopped set).
      Questionnaires in the middle and at the end of every set.
    episode: set
    group_size: 2
    max_episodes: 12
    after_groups: stop
    rewards: {per_group: 1}
    data_points: {mid: true, end: true}
    events:
      quit: {action: action.stop_session, at: [mid, end]}
      skip: {action: action.rest, at: [mid]}
    questionnaires:
      mid: {states: measured}
      end: {states: measured}
      quit: {states: measured}
    sessions:
      - session: 1
        groups: [0, 2, 4, 4, 2, 0]
      - session: 2
        groups: [3, 1, 4, 0, 2, 3]
  session:
    # Session 3, the controlled one: 15 minutes, no new set after that.
    session: 3
    max_seconds: 900
    max_episodes: 40
    # The rule-based coach: the intensity changes every 150 s in this order, and each set is
    # encouraged with probability 1/3.
    rule_based:
      difficulty_order: [4, 2, 0, 1, 3]
      seconds_per_level: 150
      reward_probability: 0.3333333333333333
    protocol_session: 1
  episode:
    difficulty: input.exercise_intensity
    reward: input.encouragement_given
    skipped: input.set_stopped
    elapsed: input.set_seconds
    # Seconds from the set's start to its mid point, and from there to its end: about 20 s at
    # intensity 0, 36 s at intensity 4.
    duration:
      distribution: lognormal
      median: {exp: {intercept: 3.0, input.exercise_intensity: 0.15}}
      sigma: 0.3
    inputs:
      # About 9 repetitions per half set at intensity 0, 2.7 at intensity 4, fewer when
      # discouraged.
      input.repetitions:
        distribution: poisson
        mean: {exp: {intercept: 2.2, input.exercise_intensity: -0.3, emotion.discouraged: -0.4}}
        accumulate: episode
      # Pauses: about 0.4 per half set at intensity 0, 1.6 at intensity 4, more when the set
      # feels too hard.
      input.pauses:
        distribution: poisson
        mean: {exp: {intercept: -1.0, input.exercise_intensity: 0.35, belief.exercise_difficulty: 0.6}}
        accumulate: episode
      # Pain (0..10) about 1 at intensity 0, 5.8 at intensity 4, more when discouraged.
      input.reported_pain:
        distribution: normal
        mean: {linear: {intercept: 1.0, input.exercise_intensity: 1.2, emotion.discouraged: 1.0}}
        sd: 1.0
