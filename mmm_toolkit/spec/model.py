"""Pydantic models of an MMM model file: the validated spec that the rest of the pipeline reads.

The schema is deliberately generic: variables of every MMM kind keyed by their canonical id
(`<kind>.<name>`), rational-reasoning terms and cognitive linkages keyed by `<target> <- <source>`,
and intentions with thresholds. Nothing here knows about any particular interaction context.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from enum import StrEnum
from typing import Annotated, Any, Literal, get_args

from pydantic import BaseModel, BeforeValidator, ConfigDict, Discriminator, Field, Tag

from mmm_toolkit.environment.spec import DeclaredEnvironment
from mmm_toolkit.spec.priors import PRIORS_DESCRIPTION, Prior

FORMAT_VERSION = 1


class StrictModel(BaseModel):
    # No NaN or infinity anywhere: a non-finite number turns a whole simulation into NaN.
    model_config = ConfigDict(
        extra="forbid", frozen=True, use_enum_values=False, allow_inf_nan=False
    )


class Kind(StrEnum):
    """The MMM variable kinds; the id prefix of every variable."""

    INPUT = "input"
    RPK = "rpk"
    PK = "pk"
    BIAS = "bias"
    BELIEF = "belief"
    GOAL = "goal"
    EMOTION = "emotion"
    CONSTANT = "constant"
    INTENTION = "intention"
    ACTION = "action"


class Module(StrEnum):
    PERCEPTION = "perception"
    COGNITION = "cognition"
    DECISION = "decision"


#: A variable's name, the part of its id after `<kind>.`.
NAME_PATTERN = "[a-z][a-z0-9_]*"


def id_pattern(*kinds: Kind) -> str:
    """A regular expression for the ids `<kind>.<name>` of the given kinds (all when none)."""
    return f"({'|'.join(k.value for k in kinds or Kind)})\\.{NAME_PATTERN}"


def _key_schema(
    pattern: str | None = None, names: Mapping[str, str] | None = None
) -> Callable[[dict[str, Any]], None]:
    """JSON Schema of a mapping's keys (`propertyNames`), for completion and key checks.

    `names` are fixed keys with their meaning; they are also listed as properties (the value
    schema of the mapping, described), so that an editor offers them.
    """

    def extend(schema: dict[str, Any]) -> None:
        choices: list[dict[str, Any]] = []
        if names:
            choices.append({"enum": list(names)})
            value = schema.get("additionalProperties", {})
            schema["properties"] = {
                key: {**value, "description": text} for key, text in names.items()
            }
        if pattern:
            choices.append({"pattern": f"^{pattern}$"})
        schema["propertyNames"] = choices[0] if len(choices) == 1 else {"anyOf": choices}

    return extend


MODULE_OF_KIND: dict[Kind, Module] = {
    Kind.INPUT: Module.PERCEPTION,
    Kind.RPK: Module.PERCEPTION,
    Kind.PK: Module.COGNITION,
    Kind.BIAS: Module.COGNITION,
    Kind.BELIEF: Module.COGNITION,
    Kind.GOAL: Module.COGNITION,
    Kind.EMOTION: Module.COGNITION,
    Kind.CONSTANT: Module.COGNITION,
    Kind.INTENTION: Module.DECISION,
    Kind.ACTION: Module.DECISION,
}

#: The state variables of cognition: they have memory and may be measured by questionnaires.
STATE_KINDS: frozenset[Kind] = frozenset({Kind.BELIEF, Kind.GOAL, Kind.EMOTION})
#: The kinds a cognitive linkage may point to.
LINKAGE_TARGET_KINDS: tuple[Kind, ...] = (Kind.PK, Kind.BIAS, Kind.BELIEF, Kind.GOAL, Kind.EMOTION)
_STATES = (Kind.BELIEF, Kind.GOAL, Kind.EMOTION)


def link_pattern(targets: tuple[Kind, ...], sources: tuple[Kind, ...]) -> str:
    """A regular expression for keys `<target> <- <source>`."""
    return f"{id_pattern(*targets)} <- {id_pattern(*sources)}"


class Scale(StrEnum):
    """Scale on which an optimizer searches a parameter (PEtab's parameterScale).

    - `lin`: the natural scale.
    - `log10`: the decimal logarithm (positive bounds only), for rates spanning decades.
    """

    LIN = "lin"
    LOG10 = "log10"


def _number_means_fixed(value: Any) -> Any:
    """A bare number is a fixed parameter; the string `estimate` one estimated with defaults."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int | float):
        return {"initial": value, "estimate": False}
    if value == "estimate":
        return {}
    return value


class ParameterBase(StrictModel):
    """PEtab-like semantics of one model parameter."""

    initial: float | None = Field(
        None,
        description="Nominal value: the value when fixed, the start point when estimated; "
        "default the middle of the bounds.",
    )
    bounds: tuple[float, float] | None = Field(
        None,
        description="Lower and upper bound (natural scale) of an estimated parameter; default "
        "the default bounds of its kind.",
    )
    scale: Scale = Field(Scale.LIN, description="Search scale of an estimated parameter.")
    estimate: bool = Field(True, description="Estimated from data (true) or fixed (false).")


class Parameter(ParameterBase):
    """A parameter: a number (fixed), `estimate` (estimated with the default bounds), or a
    mapping with bounds, initial, scale and estimate."""


# json_schema_input_type: the JSON Schema describes what users write, shorthands included.
ParameterField = Annotated[
    Parameter,
    BeforeValidator(
        _number_means_fixed, json_schema_input_type=float | Literal["estimate"] | Parameter
    ),
]


# --- variables -----------------------------------------------------------------------------


class VariableType(StrEnum):
    """Type of a variable's values.

    - `boolean`: false/true, simulated as 0/1.
    - `integer`: whole numbers (counts, answers).
    - `continuous`: real numbers.
    """

    BOOLEAN = "boolean"
    INTEGER = "integer"
    CONTINUOUS = "continuous"


class Question(StrictModel):
    """How a measured state is asked: the question text and the answer scale."""

    text: str = Field(description="The question as the participant reads it.")
    scale: tuple[int, int] = Field((0, 10), description="Lowest and highest answer.")
    low: str | None = Field(None, description="Meaning of the lowest answer.")
    high: str | None = Field(None, description="Meaning of the highest answer.")


class Access(StrEnum):
    """Perceptual access of an input (paper eq. 1).

    - `perfect`: the person perceives every value as it is.
    - `keep_last`: the person holds the last captured value (where a value is missing or the
      `captured_by` flag is false); 0 before the first capture.
    """

    PERFECT = "perfect"
    KEEP_LAST = "keep_last"


class Normalization(StrEnum):
    """How an input is scaled before perception.

    - `none`: used as recorded.
    - `participant_max`: divided by its maximum over the participant's data.
    """

    NONE = "none"
    PARTICIPANT_MAX = "participant_max"


class FixedDivisor(StrictModel):
    """A normalization by a known scale: the input divided by `divide_by` (pain / 10)."""

    divide_by: float = Field(gt=0, allow_inf_nan=False, description="The positive divisor.")


def _normalization_form(value: Any) -> str:
    """A mapping is a fixed divisor, anything else names a rule: one branch's errors only."""
    return "divisor" if isinstance(value, dict | FixedDivisor) else "rule"


InputNormalization = Annotated[
    Annotated[Normalization, Tag("rule")] | Annotated[FixedDivisor, Tag("divisor")],
    Discriminator(_normalization_form),
]


class TeacherForcing(StrictModel):
    """The value a hidden state takes when the states are reset to a data point's answers.

    Identification resets every measured state to the answers of the previous data point;
    a hidden state has no answer, so it takes a constant (`value`) or a mapping of one of
    that point's inputs: `if_true`/`if_false` for a boolean input, `scale * x + offset` else.
    """

    value: float | None = Field(None, description="A constant value.")
    input: str | None = Field(None, description="The input id whose value sets the state.")
    if_true: float | None = Field(None, description="Boolean input: the value when true.")
    if_false: float | None = Field(None, description="Boolean input: the value when false.")
    scale: float = Field(1.0, description="Numeric input: the factor of the raw input.")
    offset: float = Field(0.0, description="Numeric input: added after scaling.")


PointKind = Literal["mid", "end", "timer"]


class ActionObservation(StrictModel):
    """How data without an `action.<name>` column still show an action (for the thresholds).

    The action at a data point counts as observed active when the next row of the session is
    a record of kind `record` (e.g. quit), or when the next data point has the boolean
    `input` true (e.g. the episode was skipped); inactive otherwise. Only data points of the
    kinds in `at` observe it.
    """

    record: Literal["help", "quit"] | None = Field(
        None, description="A record row of this kind right after the point means active."
    )
    input: str | None = Field(
        None, description="A boolean input that is true at the next data point means active."
    )
    at: list[PointKind] = Field(
        default_factory=lambda: list(get_args(PointKind)),
        description="The kinds of data points at which the action is observed.",
    )


class Variable(StrictModel):
    """One variable of the path diagram. Which fields apply depends on its kind."""

    concept: str = Field(description="What the variable means, in plain words.")
    type: VariableType = Field(VariableType.CONTINUOUS, description="Type of its values.")
    range: tuple[float | None, float | None] | None = Field(
        None, description="Admissible values [low, high]; null for an open end."
    )
    initial: float | None = Field(None, description="Initial value of a state variable.")
    units: str | None = Field(None, description="Units of its values, for reports.")
    measured: bool = Field(False, description="A state asked by questionnaire (else hidden).")
    question: Question | None = Field(
        None, description="Measured states: how the questionnaire asks for the value."
    )
    access: Access = Field(Access.PERFECT, description="Inputs: perceptual access.")
    captured_by: str | None = Field(
        None, description="Inputs with keep_last access: boolean input that flags a capture."
    )
    normalize: InputNormalization = Field(
        Normalization.NONE,
        description="Inputs: none, participant_max (divide by the participant's maximum) or "
        "{divide_by: D} (divide by the fixed D).",
    )
    recorded_only: bool = Field(
        False, description="Inputs: recorded in the data but not used by this model."
    )
    value: float | None = Field(None, description="Constants: the fixed value.")
    observed: ActionObservation | None = Field(
        None, description="Actions: how the data show the action when it has no column."
    )
    teacher_forcing: TeacherForcing | None = Field(
        None,
        description="Hidden states: the value imposed when the states are reset to a data "
        "point (default: the initial value).",
    )


# --- perception ----------------------------------------------------------------------------


_FAMILY = "Function family of the term; it decides the term's parameters."


class AffineTerm(StrictModel):
    """slope * x + intercept."""

    family: Literal["affine"] = Field(description=_FAMILY)
    slope: ParameterField = Field(description="Change of the perceived knowledge per unit input.")
    intercept: ParameterField | None = Field(None, description="Value at input 0; default 0.")


class ExponentialTerm(StrictModel):
    """amplitude * exp(-decay * x) + offset."""

    family: Literal["exponential"] = Field(description=_FAMILY)
    amplitude: ParameterField = Field(description="Value above the offset at input 0.")
    decay: ParameterField = Field(description="Rate at which the term falls per unit input.")
    offset: ParameterField | None = Field(None, description="Value for a large input; default 0.")


class BooleanTerm(StrictModel):
    """if_true when the input is true, else if_false."""

    family: Literal["boolean"] = Field(description=_FAMILY)
    if_true: ParameterField = Field(description="Value when the input is true.")
    if_false: ParameterField = Field(description="Value when the input is false.")


ReasoningTerm = Annotated[
    AffineTerm | ExponentialTerm | BooleanTerm,
    Field(discriminator="family", description="One rational reasoning term (paper eq. 2)."),
]

#: The parameter fields of each function family, in the order the compiled model stores them.
FAMILY_FIELDS: dict[str, tuple[str, ...]] = {
    "affine": ("slope", "intercept"),
    "exponential": ("amplitude", "decay", "offset"),
    "boolean": ("if_true", "if_false"),
}


class Perception(StrictModel):
    """Perception: rational reasoning from inputs to reasoned perceived knowledge."""

    reasoning: dict[str, ReasoningTerm] = Field(
        default_factory=dict,
        description="Rational reasoning terms keyed `rpk.<name> <- input.<name>` (paper eq. 2).",
        json_schema_extra=_key_schema(link_pattern((Kind.RPK,), (Kind.INPUT,))),
    )


# --- cognition -----------------------------------------------------------------------------


class Schedule(StrictModel):
    """Pieces of a piecewise-constant scheduled weight (paper eq. 8).

    A value v falls in piece m when breakpoints[m-1] <= v < breakpoints[m]; a value equal to a
    breakpoint therefore takes the piece above it.
    """

    source_breakpoints: list[float] = Field(
        default_factory=list, description="Increasing values of the source that split its pieces."
    )
    source_labels: list[str] | None = Field(
        None, description="A name per source piece (one more than the breakpoints)."
    )
    target_breakpoints: list[float] = Field(
        default_factory=list, description="Increasing values of the target that split its pieces."
    )
    target_labels: list[str] | None = Field(
        None, description="A name per target piece (one more than the breakpoints)."
    )


def _schedule_shorthand(value: Any) -> Any:
    if value == "sign":
        return {"source_breakpoints": [0.0], "source_labels": ["neg", "pos"]}
    return value


ScheduleField = Annotated[
    Schedule,
    BeforeValidator(_schedule_shorthand, json_schema_input_type=Literal["sign"] | Schedule),
]


class Linkage(ParameterBase):
    """A cognitive linkage weight: scalar (fixed or estimated) or scheduled."""

    schedule: ScheduleField | None = Field(
        None, description="`sign` or breakpoints on the source (and target) value."
    )
    pieces: dict[str, ParameterField] | None = Field(
        None, description="Per-piece overrides of bounds, initial and scale, keyed by label."
    )


LinkageField = Annotated[
    Linkage,
    BeforeValidator(
        _number_means_fixed, json_schema_input_type=float | Literal["estimate"] | Linkage
    ),
]


class UpdateOrder(StrEnum):
    """Order of the computations within one model step.

    - `authors`: perceived knowledge once per step with the bias from before the step; then N
      synchronous iterations of beliefs, goals and emotions, each followed by the biases.
    - `pk_each_iteration`: as authors, but perceived knowledge is recomputed in every iteration.
    """

    AUTHORS = "authors"
    PK_EACH_ITERATION = "pk_each_iteration"


Bounds = tuple[float, float] | None


def _default_bounds_field(kind: str) -> Any:
    return Field(None, description=f"Bounds [low, high] of the weights of linkages into a {kind}.")


class DefaultBounds(StrictModel):
    """Bounds of estimated linkage weights without their own, by the kind of the linkage's
    target; an unknown kind is an error, as every unknown field."""

    pk: Bounds = _default_bounds_field("pk")
    bias: Bounds = _default_bounds_field("bias")
    belief: Bounds = _default_bounds_field("belief")
    goal: Bounds = _default_bounds_field("goal")
    emotion: Bounds = _default_bounds_field("emotion")

    def of(self, kind: Kind) -> tuple[float, float] | None:
        """The default bounds of linkages into `kind` (None: not given, or not a target)."""
        bounds: tuple[float, float] | None = getattr(self, kind.value, None)
        return bounds if kind in LINKAGE_TARGET_KINDS else None


class Cognition(StrictModel):
    """Cognition: cognitive linkages among perceived knowledge, biases and the states."""

    iterations_per_step: int = Field(
        2, ge=1, le=100, description="Synchronous updates of the states within one model step."
    )
    update_order: UpdateOrder = Field(
        UpdateOrder.AUTHORS, description="Order of the computations within one step."
    )
    self_weights: dict[str, ParameterField] = Field(
        default_factory=dict,
        description="w_ii keyed by kind (belief, goal, emotion) or by variable id; default 0.",
        json_schema_extra=_key_schema(
            id_pattern(*_STATES),
            {k.value: f"Self weight of every {k.value} without its own." for k in _STATES},
        ),
    )
    default_bounds: DefaultBounds = Field(
        default_factory=lambda: DefaultBounds(),
        description="Bounds of estimated linkage weights without their own, keyed by the "
        "target's kind (they serve linkages only).",
    )
    linkages: dict[str, LinkageField] = Field(
        default_factory=dict,
        description="Weights keyed `<target> <- <source>` (paper eq. 3).",
        json_schema_extra=_key_schema(link_pattern(LINKAGE_TARGET_KINDS, tuple(Kind))),
    )


# --- decision making -----------------------------------------------------------------------


class Comparison(StrEnum):
    """When an intention is active.

    - `>`: when its value exceeds the threshold.
    - `<`: when its value is below the threshold.
    """

    GREATER = ">"
    LESS = "<"


class Intention(StrictModel):
    """Rational intention selection (paper eq. 10): an affine value compared with a threshold."""

    terms: dict[str, ParameterField] = Field(
        description="Weights of the beliefs and goals that form the intention's value.",
        json_schema_extra=_key_schema(id_pattern()),
    )
    offset: ParameterField | None = Field(None, description="The neutral intention theta_i.")
    comparison: Comparison = Field(
        Comparison.GREATER, description="Active above (>) or below (<) the threshold."
    )
    threshold: ParameterField = Field(description="Value at which the intention turns active.")


class Selection(StrEnum):
    """Rational action selection: how active intentions become actions.

    - `one_to_one`: every active intention carries out its action.
    - `at_most_one`: the action of the active intention with the largest margin, if any.
    - `exactly_one`: the action of the intention with the largest margin, active or not.
    """

    ONE_TO_ONE = "one_to_one"
    AT_MOST_ONE = "at_most_one"
    EXACTLY_ONE = "exactly_one"


class Decision(StrictModel):
    """Decision making: rational intention selection and rational action selection."""

    selection: Selection = Field(
        Selection.ONE_TO_ONE, description="How active intentions become actions."
    )
    intentions: dict[str, Intention] = Field(
        default_factory=dict,
        description="Intentions keyed by id (paper eq. 10).",
        json_schema_extra=_key_schema(id_pattern(Kind.INTENTION)),
    )
    actions: dict[str, str] = Field(
        default_factory=dict,
        description="Action id -> the intention it carries out.",
        json_schema_extra=_key_schema(id_pattern(Kind.ACTION)),
    )


# --- later stages: control and identification ----------------------------------------------


class ObjectiveTerm(StrictModel):
    """One variable's part of the controller's cost J."""

    weight: float = Field(1.0, description="Weight of the variable in J.")
    transform: Literal["identity", "abs"] = Field(
        "identity", description="`identity`: the value as it is; `abs`: its absolute value."
    )


def _weight_means_term(value: Any) -> Any:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return {"weight": value}
    return value


ObjectiveTermField = Annotated[
    ObjectiveTerm,
    BeforeValidator(_weight_means_term, json_schema_input_type=float | ObjectiveTerm),
]


class Objective(StrictModel):
    """The cost J that the controller minimizes over its horizon."""

    terms: dict[str, ObjectiveTermField] = Field(
        default_factory=dict,
        description="Variable id -> weight in the cost J.",
        json_schema_extra=_key_schema(id_pattern()),
    )
    clip: tuple[float, float] | None = Field(None, description="Clip each value before summing.")
    step_weights: list[Annotated[float, Field(ge=0)]] | None = Field(
        None,
        description="Weight of the cost after each decision of a look-ahead over several "
        "episodes, the next one first; default 1 each.",
    )


class Constraint(StrictModel):
    """A requirement on an action of the person under the robot's choices."""

    action: str = Field(
        description="Id of the constrained action.",
        json_schema_extra={"pattern": f"^{id_pattern(Kind.ACTION)}$"},
    )
    must_be: Literal["inactive", "active"] = Field(
        "inactive", description="`inactive`: the action must not happen; `active`: it must."
    )
    strength: Literal["hard", "soft"] = Field(
        "hard", description="`hard`: never violated; `soft`: a penalty in the cost."
    )


class EpisodeControl(StrictModel):
    """Which candidate inputs are the properties of a protocol's episode.

    The controller decides at the end of every episode: the reward input's value rewards the
    finished episode (its end point carries it), the difficulty input's value is the next
    episode's difficulty.
    """

    difficulty: str | None = Field(None, description="Candidate input: the next difficulty.")
    reward: str | None = Field(
        None, description="Boolean candidate input: reward the finished episode."
    )


class InputRegression(StrictModel):
    """Inputs a person will produce, predicted by a least-squares polynomial in one input.

    Fitted per person on the training data points of the given kinds; predictions are
    clipped to each input's declared range.
    """

    inputs: list[str] = Field(min_length=1, description="The predicted input ids.")
    regressor: str = Field(description="The input they are regressed on (a candidate input).")
    kinds: list[Literal["mid", "end", "timer"]] = Field(
        ["mid"], min_length=1, description="Kinds of the training data points fitted."
    )
    degree: int = Field(1, ge=0, le=5, description="Degree of the polynomial.")


class PredictedPoint(StrictModel):
    """The inputs of a data point of an episode not yet played.

    A candidate input takes the candidate's value, a regressed input its prediction, an
    input in `values` that value; every other input is 0.
    """

    steps: int = Field(1, ge=1, description="Model steps taken with these inputs.")
    values: dict[str, float] = Field(default_factory=dict, description="Input id -> value.")
    regression: InputRegression | None = Field(
        None, description="Inputs predicted per person from the training data."
    )


class Prediction(StrictModel):
    """How a candidate becomes the inputs of the look-ahead from the current state.

    One decision: the finished episode's last inputs with the candidate's reward, then the
    `start` of the next episode; each further decision of a longer look-ahead adds the `end`
    of the episode before it, with that decision's reward, then the next `start`.
    """

    start: PredictedPoint = Field(
        default_factory=PredictedPoint, description="The next episode's first data point."
    )
    end: PredictedPoint = Field(
        default_factory=PredictedPoint, description="An episode's last data point."
    )


class StateResets(StrictModel):
    """When the controller sets its estimate to the person's answers.

    At a data point of a kind in `at` with answers: the first one of a session, then when at
    least `every_episodes` episodes or more than `every_seconds` seconds have passed since the
    last reset. Answered states take their answers, `hidden` states the given values.
    """

    at: list[Literal["mid", "end", "timer"]] = Field(
        default_factory=list, description="Kinds of data point that may reset; none: never."
    )
    every_episodes: int | None = Field(
        None, ge=1, description="Episodes since the last reset that allow another."
    )
    every_seconds: float | None = Field(
        None, ge=0, description="Seconds since the last reset after which another is allowed."
    )
    hidden: dict[str, float] = Field(
        default_factory=dict, description="Hidden state id -> its value after a reset."
    )


class Control(StrictModel):
    """The controller's decision variables, objective and constraints.

    Candidates are every combination of the candidate values, the first input varying
    slowest; ties in cost keep that order. Constraints are relaxed in this order when no
    candidate meets them: first the soft ones, then the hard ones.
    """

    candidates: dict[str, list[float | bool]] = Field(
        default_factory=dict,
        description="Input id -> the values the robot may choose.",
        json_schema_extra=_key_schema(id_pattern(Kind.INPUT)),
    )
    objective: Objective = Field(
        default_factory=Objective, description="The cost the controller minimizes."
    )
    constraints: list[Constraint] = Field(
        default_factory=list, description="Requirements on the person's actions."
    )
    episode: EpisodeControl = Field(
        default_factory=EpisodeControl,
        description="Which candidate inputs are the next episode's difficulty and reward.",
    )
    prediction: Prediction = Field(
        default_factory=Prediction,
        description="How a candidate becomes predicted data points of the next episode.",
    )
    resets: StateResets = Field(
        default_factory=StateResets,
        description="When the controller's state is reset to questionnaire answers.",
    )


class Identification(StrictModel):
    """Settings of `mmm fit`."""

    seed: int = Field(0, description="Seed of every random choice of the fit (recorded).")
    restarts: int = Field(250, ge=1, description="Optimizer starts from random points.")
    iterations: int = Field(120, ge=1, description="Iterations of the optimizer per start.")
    horizon: int = Field(
        1, ge=1, description="Steps predicted from each measured point (teacher forcing)."
    )
    horizon_weights: list[float] | None = Field(
        None, description="Weight of each predicted step in the cost; default all 1."
    )
    split_block: int = Field(
        3, ge=1, description="Data points per block of the train/test split, in time order."
    )
    split_train_per_block: int = Field(
        2, ge=1, description="Points of each block drawn at random for training."
    )
    identified_top: int = Field(
        5, ge=1, description="Starts with the lowest final costs that judge identification."
    )
    identified_within: float = Field(
        0.10, ge=0, description="Of those, the ones within this fraction of the lowest cost."
    )
    identified_max_std: float = Field(
        0.15,
        gt=0,
        description="A parameter is identified when its standard deviation over them is below.",
    )
    perception_restarts: int = Field(
        100, ge=1, description="Starts of the perception-only stage of Approaches A and B."
    )
    cost: Literal["teacher_forced", "free_run"] = Field(
        "teacher_forced",
        description="`teacher_forced`: n-step predictions from every data point (horizon); "
        "`free_run`: each session simulated from its first data point.",
    )
    variable_weights: dict[str, float] = Field(
        default_factory=dict,
        description="Weight of each measured variable in the cost (1).",
        json_schema_extra=_key_schema(id_pattern(*_STATES)),
    )
    agreement_tolerance: float = Field(
        0.01,
        ge=0,
        description="Starts within this relative cost of the best must agree (to 2 standard "
        "errors) for a parameter to count as identified.",
    )
    simplify_tolerance: float = Field(
        0.02,
        ge=0,
        description="A simplification step is kept when the validation error (training data "
        "only) rises by at most this share.",
    )
    simplify_starts: int = Field(
        20, ge=0, description="Random starts beside the warm start in each simplification refit."
    )
    prior_penalty: bool = Field(
        False,
        description="Add the parameters' priors to the cost as a MAP penalty (off: the "
        "authors' least squares).",
    )


# --- variants ------------------------------------------------------------------------------

_VARIABLES = "Every variable of the path diagram, keyed by its id `<kind>.<name>`."
_VARIABLE_KEYS = _key_schema(id_pattern())
_PERCEPTION = "Perception: rational reasoning terms."
_COGNITION = "Cognition: linkage weights, self weights and the update order."
_DECISION = "Decision making: intentions and the actions that carry them out."
_CONTROL = "The robot's choices, the cost it minimizes and its constraints."
_IDENTIFICATION = "Settings of the fit of the parameters to one person's data."


class Sections(StrictModel):
    """The sections of a model file after its variables, each optional."""

    perception: Perception = Field(default_factory=Perception, description=_PERCEPTION)
    cognition: Cognition = Field(default_factory=Cognition, description=_COGNITION)
    decision: Decision = Field(default_factory=Decision, description=_DECISION)
    control: Control = Field(default_factory=Control, description=_CONTROL)
    identification: Identification = Field(
        default_factory=Identification, description=_IDENTIFICATION
    )
    priors: dict[str, Prior] = Field(default_factory=dict, description=PRIORS_DESCRIPTION)


class Overlay(Sections):
    """A partial model document: the sections a variant adds to or replaces.

    Every field is optional; an element of a keyed collection (a variable, a linkage, ...) is
    whole, as in a model file.
    """

    variables: dict[str, Variable] = Field(
        default_factory=dict, description=_VARIABLES, json_schema_extra=_VARIABLE_KEYS
    )


class Variant(StrictModel):
    """A named overlay: removes, adds or replaces elements of the base model.

    `add` and `replace` are partial model documents (sections variables, perception,
    cognition, decision, control, identification). A replaced entry that an earlier variant
    removed is skipped, so overlays compose in any order the user gives.
    """

    description: str = Field("", description="What the variant changes, in plain words.")
    remove: list[str] = Field(
        default_factory=list,
        description="Ids of elements to remove: variables (with what only they fed) or "
        "`<target> <- <source>` links.",
    )
    add: Overlay = Field(
        default_factory=Overlay,
        description="New elements of the keyed collections, as a partial model document.",
    )
    replace: Overlay = Field(
        default_factory=Overlay,
        description="Elements and settings that take the place of the base model's, as a "
        "partial model document.",
    )


class ModelInfo(StrictModel):
    """What the model is and where it comes from."""

    name: str = Field(description="Short name of the model.")
    description: str = Field("", description="What the model is for, in plain words.")
    context: str | None = Field(None, description="Context plug-in, e.g. `chess`.")
    references: list[str] = Field(
        default_factory=list, description="Papers or reports the model comes from."
    )


class ModelSpec(Sections):
    """A whole MMM for one human-robot interaction context."""

    mmm: Literal[1] = Field(description="Format version of the model file.")
    model: ModelInfo = Field(description="Name, description and context of the model.")
    variables: dict[str, Variable] = Field(description=_VARIABLES, json_schema_extra=_VARIABLE_KEYS)
    variants: dict[str, Variant] = Field(
        default_factory=dict,
        description="Named overlays of the base model, applied with `--variant NAME`.",
        json_schema_extra=_key_schema(NAME_PATTERN),
    )
    environment: DeclaredEnvironment | None = Field(
        None,
        description="A simulated participant's context as data, instead of a Python plug-in: "
        "protocol, controlled session, episodes (docs/environment.md).",
    )


#: Sections an overlay may touch, and which of them are keyed collections of elements.
OVERLAY_COLLECTIONS: dict[tuple[str, ...], str] = {
    ("variables",): "variable",
    ("perception", "reasoning"): "reasoning term",
    ("cognition", "linkages"): "linkage",
    ("cognition", "self_weights"): "self weight",
    ("cognition", "default_bounds"): "default bound",
    ("decision", "intentions"): "intention",
    ("decision", "actions"): "action",
    ("control", "candidates"): "control candidate",
    ("control", "objective", "terms"): "objective term",
    ("priors",): "prior",
}
