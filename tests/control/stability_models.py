"""Small model files for the stability tests."""

from __future__ import annotations

#: The loop input -> rpk -> pk -> belief -> emotion -> bias -> pk of one iteration per step:
#: over (belief, emotion) one step is [[0, b], [c, 0.5]], b = bias weight, c = the piece of
#: emotion <- belief; the paper's W over the states is [[0, 0], [c, 0.5]].
LOOP_MODEL = """\
mmm: 1
model:
  name: loop
variables:
  input.x:
    concept: an input
    range: [0, 1]
  rpk.x:
    concept: reasoned x
  pk.x:
    concept: perceived x
  bias.x:
    concept: how the emotion biases x
  belief.x:
    concept: believed x
    range: [-1, 1]
  emotion.e:
    concept: an emotion
    range: [-1, 1]
perception:
  reasoning:
    rpk.x <- input.x:
      family: affine
      slope: 1
cognition:
  iterations_per_step: 1
  self_weights:
    emotion: 0.5
  linkages:
    pk.x <- rpk.x: 1
    pk.x <- bias.x: 1
    belief.x <- pk.x: 1
    bias.x <- emotion.e: {bounds: [-2, 2]}
    emotion.e <- belief.x:
      schedule: sign
      bounds: [-10, 10]
"""

#: Every feature of the step: pk each iteration, three iterations, a self weight on the
#: belief, two source breakpoints and a target breakpoint, a goal, a constant.
GENERAL_MODEL = """\
mmm: 1
model:
  name: general
variables:
  input.x:
    concept: an input
    range: [0, 1]
  input.flag:
    concept: a flag
    type: boolean
  rpk.x:
    concept: reasoned x
  pk.x:
    concept: perceived x
  bias.x:
    concept: bias
  belief.x:
    concept: believed x
    range: [-1, 1]
    measured: true
    question: {text: "x?"}
  emotion.e:
    concept: an emotion
    range: [-1, 1]
    measured: true
    question: {text: "e?"}
  goal.g:
    concept: a goal
    range: [-1, 1]
    measured: true
    question: {text: "g?"}
  constant.c:
    concept: a trait
    value: 1
perception:
  reasoning:
    rpk.x <- input.x:
      family: exponential
      amplitude: {bounds: [-2, 0]}
      decay: {bounds: [0.1, 10], scale: log10}
      offset: 1
    rpk.x <- input.flag:
      family: boolean
      if_true: {bounds: [0, 1]}
      if_false: {bounds: [-1, 0]}
cognition:
  iterations_per_step: 3
  update_order: pk_each_iteration
  self_weights:
    belief: {bounds: [0, 0.5]}
    goal: 0.8
    emotion: 0.9
  default_bounds:
    pk: [0, 1]
    bias: [-1, 1]
    goal: [-0.7, 0.7]
    emotion: [-0.7, 0.7]
  linkages:
    pk.x <- rpk.x: estimate
    pk.x <- bias.x: 1
    belief.x <- pk.x: 1
    bias.x <- emotion.e: {schedule: sign}
    emotion.e <- belief.x: {schedule: sign}
    emotion.e <- constant.c: estimate
    goal.g <- emotion.e:
      schedule: {source_breakpoints: [-0.5, 0.5], target_breakpoints: [0]}
    goal.g <- belief.x: estimate
"""
