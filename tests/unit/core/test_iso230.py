"""ISO 230-2:2014 evaluation against a hand-worked example.

The example: m = 3 targets (0°, 10°, 20°), n = 3 runs per direction, deviations in units of
u = 0.001°. Three values {a − δ, a, a + δ} have mean a and s = sqrt((δ² + 0 + δ²)/(3 − 1)) = δ.

    i | runs ↑ (u)  | x̄↑ | s↑ | runs ↓ (u) | x̄↓ | s↓
    1 | −6, −3,  0  | −3 |  3 | −2, −1, 0  | −1 |  1
    2 |  5,  7,  9  |  7 |  2 |  0,  1, 2  |  1 |  1
    3 | −1,  0,  1  |  0 |  1 |  6,  8, 10 |  8 |  2
"""

import numpy as np
import pytest

from shimcast.core import iso230
from shimcast.core.iso230 import PositioningInputError

U = 0.001  # degrees per unit of the hand example
TARGETS = np.array([0.0, 10.0, 20.0])
# rows are runs j, columns targets i
FORWARD = U * np.array([[-6.0, 5.0, -1.0], [-3.0, 7.0, 0.0], [0.0, 9.0, 1.0]])
BACKWARD = U * np.array([[-2.0, 0.0, 6.0], [-1.0, 1.0, 8.0], [0.0, 2.0, 10.0]])


def approx(values):
    return pytest.approx(np.asarray(values, dtype=float) * U, abs=1e-12)


def test_mean_unidirectional_deviation():
    # x̄↑: (−6−3+0)/3 = −3, (5+7+9)/3 = 7, (−1+0+1)/3 = 0
    assert iso230.mean_unidirectional_deviation(FORWARD) == approx([-3, 7, 0])
    # x̄↓: (−2−1+0)/3 = −1, (0+1+2)/3 = 1, (6+8+10)/3 = 8
    assert iso230.mean_unidirectional_deviation(BACKWARD) == approx([-1, 1, 8])


def test_mean_bidirectional_deviation():
    # x̄_i = (x̄↑ + x̄↓)/2: (−3−1)/2 = −2, (7+1)/2 = 4, (0+8)/2 = 4
    result = iso230.mean_bidirectional_deviation(U * np.array([-3, 7, 0]), U * np.array([-1, 1, 8]))
    assert result == approx([-2, 4, 4])


def test_reversal_value_at_positions_is_signed():
    # B_i = x̄↑ − x̄↓: −3−(−1) = −2, 7−1 = 6, 0−8 = −8
    result = iso230.reversal_value_at_positions(U * np.array([-3, 7, 0]), U * np.array([-1, 1, 8]))
    assert result == approx([-2, 6, -8])


def test_reversal_value_of_axis_takes_the_largest_magnitude():
    # B = max|B_i| = max(2, 6, 8) = 8, although the largest signed B_i is 6
    assert iso230.reversal_value_of_axis(U * np.array([-2, 6, -8])) == pytest.approx(8 * U)


def test_mean_reversal_value_is_the_signed_mean():
    # B̄ = (−2 + 6 − 8)/3 = −4/3
    assert iso230.mean_reversal_value_of_axis(U * np.array([-2, 6, -8])) == pytest.approx(
        -4 / 3 * U
    )


def test_repeatability_standard_uncertainty_uses_n_minus_1():
    # ↑ i=1: deviations from the mean −3 are −3, 0, 3 → Σ² = 18, /(3−1) = 9 → s = 3
    #   (a population estimator would give sqrt(18/3) = 2.449)
    # ↑ i=2: −2, 0, 2 → 8/2 = 4 → 2;  ↑ i=3: −1, 0, 1 → 2/2 = 1 → 1
    assert iso230.repeatability_standard_uncertainty(FORWARD) == approx([3, 2, 1])
    # ↓: {−2,−1,0} → 1, {0,1,2} → 1, {6,8,10} → 2
    assert iso230.repeatability_standard_uncertainty(BACKWARD) == approx([1, 1, 2])


def test_repeatability_standard_uncertainty_with_two_runs():
    # n = 2, runs {0, 2}: deviations −1, 1 → Σ² = 2, /(2−1) = 2 → s = sqrt(2)
    runs = U * np.array([[0.0, 4.0], [2.0, 4.0]])
    assert iso230.repeatability_standard_uncertainty(runs) == pytest.approx(
        [np.sqrt(2) * U, 0.0], abs=1e-15
    )


def test_unidirectional_repeatability_at_positions():
    # R_i↑ = 4 s_i↑: 4·3 = 12, 4·2 = 8, 4·1 = 4
    assert iso230.unidirectional_repeatability_at_positions(U * np.array([3, 2, 1])) == approx(
        [12, 8, 4]
    )


def test_bidirectional_repeatability_at_positions():
    # i=1: 2·3 + 2·1 + |−2| = 10, R↑ = 12, R↓ = 4 → 12 (the unidirectional term wins)
    # i=2: 2·2 + 2·1 + |6|  = 12, R↑ = 8,  R↓ = 4 → 12
    # i=3: 2·1 + 2·2 + |−8| = 14, R↑ = 4,  R↓ = 8 → 14
    result = iso230.bidirectional_repeatability_at_positions(
        U * np.array([3, 2, 1]), U * np.array([1, 1, 2]), U * np.array([-2, 6, -8])
    )
    assert result == approx([12, 12, 14])


def test_repeatability_of_axis():
    # R↑ = max(12, 8, 4) = 12, R↓ = max(4, 4, 8) = 8, R = max(12, 12, 14) = 14
    assert iso230.unidirectional_repeatability_of_axis(U * np.array([12, 8, 4])) == pytest.approx(
        12 * U
    )
    assert iso230.unidirectional_repeatability_of_axis(U * np.array([4, 4, 8])) == pytest.approx(
        8 * U
    )
    assert iso230.bidirectional_repeatability_of_axis(U * np.array([12, 12, 14])) == pytest.approx(
        14 * U
    )


def test_systematic_deviation():
    up, down = U * np.array([-3, 7, 0]), U * np.array([-1, 1, 8])
    # E↑ = 7 − (−3) = 10, E↓ = 8 − (−1) = 9
    assert iso230.unidirectional_systematic_deviation(up) == pytest.approx(10 * U)
    assert iso230.unidirectional_systematic_deviation(down) == pytest.approx(9 * U)
    # E = max(−3, 7, 0, −1, 1, 8) − min(...) = 8 − (−3) = 11, more than either direction alone
    assert iso230.bidirectional_systematic_deviation(up, down) == pytest.approx(11 * U)


def test_mean_bidirectional_deviation_range():
    # M = max(−2, 4, 4) − min(−2, 4, 4) = 6
    assert iso230.mean_bidirectional_deviation_range(U * np.array([-2, 4, 4])) == pytest.approx(
        6 * U
    )


def test_accuracy():
    up, s_up = U * np.array([-3, 7, 0]), U * np.array([3, 2, 1])
    down, s_down = U * np.array([-1, 1, 8]), U * np.array([1, 1, 2])
    # A↑: x̄↑ + 2s↑ = 3, 11, 2 → max 11; x̄↑ − 2s↑ = −9, 3, −2 → min −9; A↑ = 20
    assert iso230.unidirectional_accuracy(up, s_up) == pytest.approx(20 * U)
    # A↓: x̄↓ + 2s↓ = 1, 3, 12 → max 12; x̄↓ − 2s↓ = −3, −1, 4 → min −3; A↓ = 15
    assert iso230.unidirectional_accuracy(down, s_down) == pytest.approx(15 * U)
    # A = max(11, 12) − min(−9, −3) = 12 + 9 = 21
    assert iso230.bidirectional_accuracy(up, s_up, down, s_down) == pytest.approx(21 * U)


def test_evaluate_whole_example():
    result = iso230.evaluate(TARGETS, FORWARD, BACKWARD)
    assert set(result.figures) == set(iso230.FIGURE_KEYS)
    expected_units = {
        "accuracy_deg": 21,
        "accuracy_up_deg": 20,
        "accuracy_down_deg": 15,
        "reversal_value_deg": 8,
        "mean_reversal_value_deg": -4 / 3,
        "repeatability_deg": 14,
        "repeatability_up_deg": 12,
        "repeatability_down_deg": 8,
        "systematic_deviation_deg": 11,
        "systematic_deviation_up_deg": 10,
        "systematic_deviation_down_deg": 9,
        "mean_bidirectional_range_deg": 6,
    }
    for key, units in expected_units.items():
        assert result.figures[key] == pytest.approx(units * U, abs=1e-12), key
    assert result.runs_up == 3 and result.runs_down == 3
    assert result.targets_deg == (0.0, 10.0, 20.0)
    assert [tuple(row) for row in result.per_target] == [iso230.PER_TARGET_KEYS] * 3
    second = result.per_target[1]
    expected_row = {
        "target_deg": 10.0,
        "mean_up_deg": 7 * U,
        "mean_down_deg": 1 * U,
        "mean_deg": 4 * U,
        "reversal_deg": 6 * U,
        "s_up_deg": 2 * U,
        "s_down_deg": 1 * U,
        "repeatability_up_deg": 8 * U,
        "repeatability_down_deg": 4 * U,
        "repeatability_deg": 12 * U,
    }
    assert second == pytest.approx(expected_row, abs=1e-12)
    assert all(isinstance(v, float) for v in second.values())


def test_evaluate_accepts_lists_and_unequal_run_counts():
    result = iso230.evaluate(
        [0.0, 90.0], [[0.001, 0.002], [0.003, 0.002]], [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    )
    # ↑ i=1 runs {1, 3} u: mean 2, s = sqrt(2); ↓ all zero → B_1 = 2 u
    assert result.runs_up == 2 and result.runs_down == 3
    assert result.per_target[0]["s_up_deg"] == pytest.approx(np.sqrt(2) * U)
    assert result.figures["reversal_value_deg"] == pytest.approx(2 * U)


@pytest.mark.parametrize(
    ("targets", "forward", "backward", "field", "words"),
    [
        ([0.0, 10.0, 20.0], FORWARD[:1], BACKWARD, "forward", "at least 2"),
        ([0.0, 10.0, 20.0], FORWARD, BACKWARD[:1], "backward", "at least 2"),
        ([0.0, 10.0, 20.0], [[0, 0, 0], [0, 0]], BACKWARD, "forward", "ragged"),
        ([0.0, 10.0, 20.0], FORWARD, [[0, 0, 0], [0, 0, 0, 0]], "backward", "ragged"),
        ([0.0, 10.0, 20.0], FORWARD[:, :2], BACKWARD, "forward", "3 targets"),
        ([0.0, 20.0, 10.0], FORWARD, BACKWARD, "targets_deg", "strictly increasing"),
        ([0.0, 10.0, 10.0], FORWARD, BACKWARD, "targets_deg", "duplicate"),
        ([0.0], FORWARD[:, :1], BACKWARD[:, :1], "targets_deg", "at least 2"),
        ([0.0, np.nan, 20.0], FORWARD, BACKWARD, "targets_deg", "finite"),
        ([0.0, 10.0, 20.0], [[0, 0, np.inf], [0, 0, 0]], BACKWARD, "forward", "finite"),
        ([0.0, 10.0, 20.0], FORWARD, [[0, 0, 0], [np.nan, 0, 0]], "backward", "finite"),
        ([0.0, 10.0, 20.0], [0.0, 0.0, 0.0], BACKWARD, "forward", "2-D"),
    ],
)
def test_evaluate_rejects_what_the_standard_cannot_evaluate(
    targets, forward, backward, field, words
):
    with pytest.raises(PositioningInputError) as caught:
        iso230.evaluate(targets, forward, backward)
    assert caught.value.field == field
    assert words in str(caught.value)
    assert isinstance(caught.value, ValueError)


def _example_csv(direction_up="up", direction_down="down", header=True):
    lines = ["target,run,direction,deviation"] if header else []
    for direction, table in ((direction_up, FORWARD), (direction_down, BACKWARD)):
        for j, run in enumerate(table, start=1):
            # backward runs are written in the order they are taken: descending targets
            order = range(3) if table is FORWARD else reversed(range(3))
            lines += [f"{TARGETS[i]},{j},{direction},{float(run[i])!r}" for i in order]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    ("up", "down", "header"),
    [("up", "down", True), ("forward", "backward", False), ("+", "-", True), ("↑", "↓", False)],
)
def test_parse_positioning_csv_round_trip(up, down, header):
    targets, forward, backward = iso230.parse_positioning_csv(_example_csv(up, down, header))
    np.testing.assert_array_equal(targets, TARGETS)
    np.testing.assert_array_equal(forward, FORWARD)
    np.testing.assert_array_equal(backward, BACKWARD)
    assert iso230.evaluate(targets, forward, backward).figures["accuracy_deg"] == pytest.approx(
        21 * U
    )


def test_parse_positioning_csv_skips_blank_and_comment_lines_and_keeps_run_order():
    text = "# rotary calibrator, C axis\n\n0,b,UP,0.5\n10,b,up,0.6\n0,a,up,0.1\n10,a,up,0.2\n"
    text += "0,x,Down,0\n10,x,down,0\n0,y,down,0\n10,y,down,0\n"
    targets, forward, backward = iso230.parse_positioning_csv(text)
    np.testing.assert_array_equal(targets, [0.0, 10.0])
    np.testing.assert_array_equal(forward, [[0.5, 0.6], [0.1, 0.2]])
    assert backward.shape == (2, 2)


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("target,run,direction,deviation\n0,1,up,0.1\n10,1,sideways,0.2\n", 3, "direction"),
        ("0,1,up,0.1\n10,1,up,abc\n", 2, "not a number"),
        ("0,1,up,0.1\nten,1,up,0.1\n", 2, "not a number"),
        ("0,1,up,0.1\n0,1,up,0.2\n", 2, "repeats target"),
        ("0,1,up,0.1\n10,1,up,nan\n", 2, "finite"),
        ("0,1,up\n", 1, "4 columns"),
        ("0,1,up,0.1\n10,,up,0.1\n", 2, "run is empty"),
    ],
)
def test_parse_positioning_csv_errors_name_the_line(text, line, words):
    with pytest.raises(PositioningInputError) as caught:
        iso230.parse_positioning_csv(text)
    assert caught.value.line == line
    assert f"line {line}" in str(caught.value)
    assert words in str(caught.value)


def test_parse_positioning_csv_missing_target_in_a_run():
    text = "0,1,up,0\n10,1,up,0\n0,2,up,0\n0,1,down,0\n10,1,down,0\n"
    with pytest.raises(PositioningInputError) as caught:
        iso230.parse_positioning_csv(text)
    assert caught.value.field == "forward"
    assert "run '2'" in str(caught.value) and "10" in str(caught.value)


def test_parse_positioning_csv_empty():
    with pytest.raises(PositioningInputError, match="no data rows"):
        iso230.parse_positioning_csv("target,run,direction,deviation\n")
