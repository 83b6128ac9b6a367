"""The compiled model: a validated spec lowered to flat numpy arrays.

Layout. Every non-input variable that carries a value within a step (rpk, pk, bias, beliefs,
goals, emotions, constants) has one slot in the value vector `x`; inputs are a separate array.
Parameters form one flat vector `theta` over *all* parameters (fixed ones at their value), so
a kernel reads every coefficient as `theta[index]`; `estimated` selects the free ones.

Linkages are stored per stage (pk, states, bias) in CSR form: for each target, its self
weight and the range of its incoming linkages in the order the model file lists them (the
summation order of the authors' code). A scheduled weight owns a contiguous block of
parameter indices, one per piece, and its breakpoints.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from mmm_toolkit.errors import ParameterError
from mmm_toolkit.spec.parameters import ParameterInfo

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

FAMILY_AFFINE, FAMILY_EXPONENTIAL, FAMILY_BOOLEAN = 0, 1, 2


#: Stages of cognition, in the order of `CognitionTable.stage_bounds`.
STAGE_PK, STAGE_STATES, STAGE_BIAS = 0, 1, 2


@dataclass(frozen=True)
class CognitionTable:
    """The targets of every stage, one CSR over all of them.

    A stage is one synchronous update: every target computed from the current x, then all
    written. Targets of stage g are rows stage_bounds[g] to stage_bounds[g + 1].
    """

    targets: IntArray  # slot of each target in x
    self_param: IntArray  # theta index of the target's self weight, -1 for none
    link_start: IntArray  # len(targets) + 1 offsets into the linkage table
    stage_bounds: IntArray  # 4 offsets into targets: pk, states, bias


@dataclass(frozen=True)
class LinkageTable:
    """All linkages of all stages; rows are referenced by CognitionTable.link_start."""

    keys: tuple[str, ...]
    source: IntArray  # slot of the source in x
    target: IntArray  # slot of the target in x (for target-scheduled weights)
    piece_start: IntArray  # offsets into piece_param
    piece_param: IntArray  # theta index of each piece's weight
    source_bp_start: IntArray
    source_bp: FloatArray
    target_bp_start: IntArray
    target_bp: FloatArray


@dataclass(frozen=True)
class PerceptionTable:
    """Rational-reasoning terms, summed in order into their rpk slot."""

    target: IntArray  # slot in x
    input: IntArray  # column of the perceived data
    family: IntArray
    params: IntArray  # (n_terms, 3) theta indices, -1 for an absent field
    rpk_slots: IntArray  # every rpk slot (reset to 0 before summation)


@dataclass(frozen=True)
class DecisionTable:
    intention_ids: tuple[str, ...]
    action_ids: tuple[str, ...]
    term_intention: IntArray
    term_slot: IntArray
    term_param: IntArray
    offset_param: IntArray  # -1 for none
    threshold_param: IntArray
    sign: FloatArray  # +1 for '>', -1 for '<': active iff sign * (value - threshold) > 0
    action_intention: IntArray
    selection: str

    @cached_property
    def incidence(self) -> sparse.csr_array:
        """(intentions x terms) 1 where a term belongs to an intention, in the terms' order."""
        n_terms = len(self.term_slot)
        return sparse.csr_array(
            (np.ones(n_terms), (self.term_intention, np.arange(n_terms))),
            shape=(len(self.intention_ids), n_terms),
        )


@dataclass(frozen=True)
class InputTable:
    ids: tuple[str, ...]
    boolean: BoolArray
    normalize: BoolArray  # divided by the participant's maximum (a normalization mapping)
    fixed_divisor: FloatArray  # the declared `divide_by`, 1 for the others
    keep_last: BoolArray
    captured_by: IntArray  # column of the capture flag, -1 for none
    read: BoolArray  # read by rational reasoning or as a capture flag

    @property
    def read_ids(self) -> tuple[str, ...]:
        """The inputs a data set must have for this model."""
        return tuple(i for i, read in zip(self.ids, self.read, strict=True) if read)


@dataclass(frozen=True)
class CompiledModel:
    """Flat arrays of one model; evaluates batches of parameter sets through the kernels."""

    name: str
    variant_names: tuple[str, ...]
    slots: tuple[str, ...]
    state_slots: IntArray
    measured_slots: IntArray
    initial_x: FloatArray
    inputs: InputTable
    parameters: tuple[ParameterInfo, ...]
    nominal: FloatArray
    estimated: IntArray
    perception: PerceptionTable
    linkages: LinkageTable
    cognition: CognitionTable
    iterations: int
    pk_each_iteration: bool
    decision: DecisionTable

    # -- names ---------------------------------------------------------------------------

    @property
    def parameter_ids(self) -> tuple[str, ...]:
        return tuple(p.id for p in self.parameters)

    @property
    def estimated_ids(self) -> tuple[str, ...]:
        return tuple(self.parameters[i].id for i in self.estimated)

    @property
    def state_ids(self) -> tuple[str, ...]:
        return tuple(self.slots[i] for i in self.state_slots)

    @property
    def measured_ids(self) -> tuple[str, ...]:
        return tuple(self.slots[i] for i in self.measured_slots)

    def slot(self, variable_id: str) -> int:
        try:
            return self.slots.index(variable_id)
        except ValueError:
            raise ParameterError(f"the model has no variable '{variable_id}'") from None

    # -- parameter vectors ---------------------------------------------------------------

    def parameter_vector(
        self, values: Mapping[str, float], *, require_all: bool = True
    ) -> FloatArray:
        """theta from values by id (natural scale); fixed ones default to their value."""
        index = {pid: i for i, pid in enumerate(self.parameter_ids)}
        unknown = sorted(set(values) - set(index))
        if unknown:
            raise ParameterError(
                f"unknown parameter id(s) for model '{self.name}': {', '.join(unknown)}"
            )
        missing = [pid for pid in self.estimated_ids if pid not in values]
        if require_all and missing:
            raise ParameterError(
                f"{len(missing)} estimated parameter(s) without a value: {', '.join(missing)}"
            )
        theta = self.nominal.copy()
        for pid, value in values.items():
            theta[index[pid]] = float(value)
        return theta

    def with_estimated(self, free: FloatArray, base: FloatArray | None = None) -> FloatArray:
        """Full theta batch (B, P) from values of the estimated parameters only (B, E)."""
        free = np.atleast_2d(np.asarray(free, dtype=np.float64))
        if free.shape[-1] != len(self.estimated):
            raise ParameterError(
                f"expected {len(self.estimated)} estimated values, got {free.shape[-1]}"
            )
        theta = np.broadcast_to(
            self.nominal if base is None else base, (free.shape[0], *self.nominal.shape)
        ).copy()
        theta[:, self.estimated] = free
        return theta

    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper bounds of the estimated parameters (natural scale)."""
        lower = np.array([self.parameters[i].lower for i in self.estimated])
        upper = np.array([self.parameters[i].upper for i in self.estimated])
        return lower, upper

    def log_scaled(self) -> BoolArray:
        return np.array([self.parameters[i].scale.value == "log10" for i in self.estimated])

    def to_search_scale(self, free: FloatArray) -> FloatArray:
        out = np.array(free, dtype=np.float64, copy=True)
        mask = self.log_scaled()
        out[..., mask] = np.log10(out[..., mask])
        return out

    def from_search_scale(self, z: FloatArray) -> FloatArray:
        out = np.array(z, dtype=np.float64, copy=True)
        mask = self.log_scaled()
        out[..., mask] = 10.0 ** out[..., mask]
        return out


def as_index(values: Sequence[int]) -> IntArray:
    return np.asarray(values, dtype=np.int64).reshape(-1)
