"""The target: on 24 chess parameter sets of known behaviour, the verdict agrees >= 22 times.

Seeded (the draw, the typical sessions); the truth comes from free runs, not from the
analysis: half of the sets grow by >= 4x between the second and the last quarter of 40 steps.
"""

from __future__ import annotations

from pathlib import Path

from mmm_toolkit.api import load_model
from mmm_toolkit.contexts.chess.simulation import default_protocol, environment
from mmm_toolkit.control.agreement import agreement
from mmm_toolkit.participants import typical_sessions
from mmm_toolkit.simulate import participant_maxima

SHIPPED = Path(__file__).resolve().parents[2] / "models" / "chess_nao.yaml"


def test_the_verdict_agrees_with_free_runs_where_the_paper_w_does_not() -> None:
    loaded = load_model(SHIPPED)
    model = loaded.compile()
    inputs = typical_sessions(model, default_protocol(), environment(), 0)
    result = agreement(
        loaded.spec, model, inputs, participant_maxima(model, inputs), seed=0, certify=False
    )
    assert sum(result.diverging) == 12 and len(result.verdicts) == 24
    assert result.agree >= 22
    assert result.paper_agree == 12  # W is triangular: it calls every set stable
