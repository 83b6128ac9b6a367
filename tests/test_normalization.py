"""Input normalization: a fixed divisor (`normalize: {divide_by: D}`) beside participant maxima."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TINY_MODEL, WriteYaml

from mmm_toolkit.api import load_model
from mmm_toolkit.compile import CompiledModel
from mmm_toolkit.simulate import participant_maxima, perceive, simulate

X_INPUT = "  input.x:\n    concept: an input\n"


def _model(write_yaml: WriteYaml, normalize: str) -> CompiledModel:
    text = TINY_MODEL.replace(X_INPUT, f"{X_INPUT}    normalize: {normalize}\n")
    return load_model(write_yaml(text)).compile()


#: Columns input.x, input.flag.
INPUTS = np.array([[5.0, 1.0], [20.0, 0.0], [-3.0, 1.0]])


def test_a_fixed_divisor_divides_and_is_never_replaced_by_maxima(write_yaml: WriteYaml) -> None:
    model = _model(write_yaml, "{divide_by: 10}")
    assert participant_maxima(model, INPUTS) == {}
    for normalization in (None, {"input.x": 20.0}):
        perceived = perceive(model, INPUTS, normalization)
        np.testing.assert_allclose(perceived[:, 0], [0.5, 2.0, -0.3])
        np.testing.assert_array_equal(perceived[:, 1], [1.0, 0.0, 1.0])


def test_participant_max_still_divides_by_the_maximum(write_yaml: WriteYaml) -> None:
    model = _model(write_yaml, "participant_max")
    maxima = participant_maxima(model, INPUTS)
    assert maxima == {"input.x": 20.0}
    np.testing.assert_allclose(perceive(model, INPUTS, maxima)[:, 0], [0.25, 1.0, -0.15])


def test_a_simulation_reasons_on_the_divided_input(write_yaml: WriteYaml) -> None:
    model = _model(write_yaml, "{divide_by: 4}")
    values = {
        "rpk.x <- input.x : slope": 1.5,
        "rpk.x <- input.flag : if_true": 0.25,
        "rpk.x <- input.flag : if_false": -0.5,
    }
    theta = model.parameter_vector(values, require_all=False)
    frame = simulate(model, theta, INPUTS).frame()  # default normalization: the maxima
    # rpk.x = 1.5 * x / 4 + (0.25 if flag else -0.5), the intercept being 0.
    expected = [1.5 * 5 / 4 + 0.25, 1.5 * 20 / 4 - 0.5, 1.5 * -3 / 4 + 0.25]
    np.testing.assert_allclose(frame["rpk.x"].to_numpy(), expected)


@pytest.mark.parametrize(
    ("normalize", "message"),
    [
        ("{divide_by: 0}", "'divide_by': input should be greater than 0"),
        ("{divide_by: .inf}", "'divide_by' must be a finite number"),
        ("{divide: 3}", "missing required field 'divide_by'"),
        ("maximum", "'normalize': input should be 'none' or 'participant_max'"),
    ],
)
def test_a_bad_normalization_is_one_located_problem(
    write_yaml: WriteYaml, normalize: str, message: str
) -> None:
    from mmm_toolkit.api import validate_file

    report = validate_file(
        write_yaml(TINY_MODEL.replace(X_INPUT, f"{X_INPUT}    normalize: {normalize}\n"))
    )
    assert report.spec is None
    assert message in report.problems[0].message
    assert report.problems[0].location.line == 7
