"""Pydantic models of an MMM model file: the validated spec that the rest of the pipeline reads.

The schema is deliberately generic: variables of every MMM kind keyed by their canonical id
(`<kind>.<name>`), rational-reasoning terms and cognitive linkages keyed by `<target> <- <source>`,
and intentions with thresholds. Nothing here knows about any particular interaction context.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Any, Literal, get_args

from pydantic import BaseModel, BeforeValidator, ConfigDict, Discriminator, Field, Tag

FORMAT_VERSION = 1


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, use_enum_values=False)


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


class Scale(StrEnum):
    """Scale on which an optimizer searches a parameter (PEtab's parameterScale)."""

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
        None, description="Nominal value: the value when fixed, the start point when estimated."
    )
    bounds: tuple[float, float] | None = Field(
        None, description="Lower and upper bound (natural scale) of an estimated parameter."
    )
    scale: Scale = Field(Scale.LIN, description="Search scale of an estimated parameter.")
    estimate: bool = Field(True, description="Estimated from data (true) or fixed (false).")


class Parameter(ParameterBase):
    """A parameter: a number (fixed), `estimate`, or a mapping with bounds, initial and scale."""


# json_schema_input_type: the JSON Schema describes what users write, shorthands included.
ParameterField = Annotated[
    Parameter,
    BeforeValidator(
        _number_means_fixed, json_schema_input_type=float | Literal["estimate"] | Parameter
    ),
]


# --- variables -----------------------------------------------------------------------------


class VariableType(StrEnum):
    BOOLEAN = "boolean"
    INTEGER = "integer"
    CONTINUOUS = "continuous"


class Question(StrictModel):
    """How a measured state is asked: the question text and the answer scale."""

    text: str
    scale: tuple[int, int] = Field((0, 10), description="Lowest and highest answer.")
    low: str | None = Field(None, description="Meaning of the lowest answer.")
    high: str | None = Field(None, description="Meaning of the highest answer.")


class Access(StrEnum):
    """Perceptual access of an input (paper eq. 1)."""

    PERFECT = "perfect"
    KEEP_LAST = "keep_last"


class Normalization(StrEnum):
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
    type: VariableType = VariableType.CONTINUOUS
    range: tuple[float | None, float | None] | None = Field(
        None, description="Admissible values [low, high]; null for an open end."
    )
    initial: float | None = Field(None, description="Initial value of a state variable.")
    units: str | None = None
    measured: bool = Field(False, description="A state asked by questionnaire (else hidden).")
    question: Question | None = None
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


class AffineTerm(StrictModel):
    """slope * x + intercept."""

    family: Literal["affine"]
    slope: ParameterField
    intercept: ParameterField | None = None


class ExponentialTerm(StrictModel):
    """amplitude * exp(-decay * x) + offset."""

    family: Literal["exponential"]
    amplitude: ParameterField
    decay: ParameterField
    offset: ParameterField | None = None


class BooleanTerm(StrictModel):
    """if_true when the input is true, else if_false."""

    family: Literal["boolean"]
    if_true: ParameterField
    if_false: ParameterField


ReasoningTerm = Annotated[AffineTerm | ExponentialTerm | BooleanTerm, Field(discriminator="family")]

#: The parameter fields of each function family, in the order the compiled model stores them.
FAMILY_FIELDS: dict[str, tuple[str, ...]] = {
    "affine": ("slope", "intercept"),
    "exponential": ("amplitude", "decay", "offset"),
    "boolean": ("if_true", "if_false"),
}


class Perception(StrictModel):
    reasoning: dict[str, ReasoningTerm] = Field(
        default_factory=dict,
        description="Rational reasoning terms keyed `rpk.<name> <- input.<name>` (paper eq. 2).",
    )


# --- cognition -----------------------------------------------------------------------------


class Schedule(StrictModel):
    """Pieces of a piecewise-constant scheduled weight (paper eq. 8).

    A value v falls in piece m when breakpoints[m-1] <= v < breakpoints[m]; a value equal to a
    breakpoint therefore takes the piece above it.
    """

    source_breakpoints: list[float] = Field(default_factory=list)
    source_labels: list[str] | None = None
    target_breakpoints: list[float] = Field(default_factory=list)
    target_labels: list[str] | None = None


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

    authors: perceived knowledge once per step with the bias from before the step; then N
    synchronous iterations of beliefs, goals and emotions, each followed by the biases.
    pk_each_iteration: as authors, but perceived knowledge is recomputed in every iteration.
    """

    AUTHORS = "authors"
    PK_EACH_ITERATION = "pk_each_iteration"


class Cognition(StrictModel):
    iterations_per_step: int = Field(2, ge=1, le=100)
    update_order: UpdateOrder = UpdateOrder.AUTHORS
    self_weights: dict[str, ParameterField] = Field(
        default_factory=dict,
        description="w_ii keyed by kind (belief, goal, emotion) or by variable id; default 0.",
    )
    default_bounds: dict[str, tuple[float, float]] = Field(
        default_factory=dict,
        description="Bounds of estimated weights without their own, keyed by target kind.",
    )
    linkages: dict[str, LinkageField] = Field(
        default_factory=dict, description="Weights keyed `<target> <- <source>` (paper eq. 3)."
    )


# --- decision making -----------------------------------------------------------------------


class Comparison(StrEnum):
    GREATER = ">"
    LESS = "<"


class Intention(StrictModel):
    """Rational intention selection (paper eq. 10): an affine value compared with a threshold."""

    terms: dict[str, ParameterField] = Field(
        description="Weights of the beliefs and goals that form the intention's value."
    )
    offset: ParameterField | None = Field(None, description="The neutral intention theta_i.")
    comparison: Comparison = Comparison.GREATER
    threshold: ParameterField


class Selection(StrEnum):
    """Rational action selection: how active intentions become actions."""

    ONE_TO_ONE = "one_to_one"
    AT_MOST_ONE = "at_most_one"
    EXACTLY_ONE = "exactly_one"


class Decision(StrictModel):
    selection: Selection = Selection.ONE_TO_ONE
    intentions: dict[str, Intention] = Field(default_factory=dict)
    actions: dict[str, str] = Field(
        default_factory=dict, description="Action id -> the intention it carries out."
    )


# --- later stages: control and identification ----------------------------------------------


class ObjectiveTerm(StrictModel):
    weight: float = 1.0
    transform: Literal["identity", "abs"] = "identity"


def _weight_means_term(value: Any) -> Any:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return {"weight": value}
    return value


ObjectiveTermField = Annotated[
    ObjectiveTerm,
    BeforeValidator(_weight_means_term, json_schema_input_type=float | ObjectiveTerm),
]


class Objective(StrictModel):
    terms: dict[str, ObjectiveTermField] = Field(
        default_factory=dict, description="Variable id -> weight in the cost J."
    )
    clip: tuple[float, float] | None = Field(None, description="Clip each value before summing.")


class Constraint(StrictModel):
    action: str
    must_be: Literal["inactive", "active"] = "inactive"
    strength: Literal["hard", "soft"] = "hard"


class Control(StrictModel):
    """The controller's decision variables, objective and constraints."""

    candidates: dict[str, list[float | bool]] = Field(
        default_factory=dict, description="Input id -> the values the robot may choose."
    )
    objective: Objective = Field(default_factory=Objective)
    constraints: list[Constraint] = Field(default_factory=list)


class Identification(StrictModel):
    """Settings of `mmm fit`."""

    seed: int = 0
    restarts: int = Field(250, ge=1)
    iterations: int = Field(120, ge=1)
    horizon: int = Field(1, ge=1)
    horizon_weights: list[float] | None = None
    split_block: int = Field(3, ge=1)
    split_train_per_block: int = Field(2, ge=1)
    identified_top: int = Field(5, ge=1)
    identified_within: float = Field(0.10, ge=0)
    identified_max_std: float = Field(0.15, gt=0)
    perception_restarts: int = Field(
        100, ge=1, description="Starts of the perception-only stage of Approaches A and B."
    )
    cost: Literal["teacher_forced", "free_run"] = Field(
        "teacher_forced",
        description="teacher_forced: n-step predictions from every data point (horizon); "
        "free_run: each session simulated from its first data point.",
    )
    variable_weights: dict[str, float] = Field(
        default_factory=dict, description="Weight of each measured variable in the cost (1)."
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


# --- variants ------------------------------------------------------------------------------


class Variant(StrictModel):
    """A named overlay: removes, adds or replaces elements of the base model.

    `add` and `replace` are partial model documents (sections variables, perception,
    cognition, decision, control, identification). A replaced entry that an earlier variant
    removed is skipped, so overlays compose in any order the user gives.
    """

    description: str = ""
    remove: list[str] = Field(default_factory=list, description="Ids of elements to remove.")
    add: dict[str, Any] = Field(default_factory=dict)
    replace: dict[str, Any] = Field(default_factory=dict)


class ModelInfo(StrictModel):
    name: str
    description: str = ""
    context: str | None = Field(None, description="Context plug-in, e.g. `chess`.")
    references: list[str] = Field(default_factory=list)


class ModelSpec(StrictModel):
    """A whole MMM for one human-robot interaction context."""

    mmm: Literal[1] = Field(description="Format version of the model file.")
    model: ModelInfo
    variables: dict[str, Variable]
    perception: Perception = Field(default_factory=Perception)
    cognition: Cognition = Field(default_factory=Cognition)
    decision: Decision = Field(default_factory=Decision)
    control: Control = Field(default_factory=Control)
    identification: Identification = Field(default_factory=Identification)
    variants: dict[str, Variant] = Field(default_factory=dict)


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
}
