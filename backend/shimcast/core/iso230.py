"""ISO 230-2:2014 evaluation of the positioning accuracy and repeatability of an axis.

A positioning run gives, for target positions P_i (i = 1..m) and runs j = 1..n in each approach
direction (↑ positive, ↓ negative), positional deviations x_ij = P_ij − P_i (ISO 230-2:2014, 3.5).
Each function below implements one term of clause 3 ("Terms and definitions") of the standard,
whose numbered definitions carry the evaluation formulae; the clause number and the standard's
term are given in every docstring. Angles are degrees throughout.

Arrays of runs have shape (n, m): one row per run, one column per target, each row aligned to the
ascending targets whatever order the run visited them in. Per-position results have shape (m,).
The coverage factor of the standard (2, i.e. "± 2 s") is fixed, as the standard fixes it.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

COVERAGE_FACTOR = 2.0
"""k in ISO 230-2:2014, 3.9; the standard evaluates A and R with k = 2."""

FIGURE_KEYS = (
    "accuracy_deg",
    "accuracy_up_deg",
    "accuracy_down_deg",
    "reversal_value_deg",
    "mean_reversal_value_deg",
    "repeatability_deg",
    "repeatability_up_deg",
    "repeatability_down_deg",
    "systematic_deviation_deg",
    "systematic_deviation_up_deg",
    "systematic_deviation_down_deg",
    "mean_bidirectional_range_deg",
)

PER_TARGET_KEYS = (
    "target_deg",
    "mean_up_deg",
    "mean_down_deg",
    "mean_deg",
    "reversal_deg",
    "s_up_deg",
    "s_down_deg",
    "repeatability_up_deg",
    "repeatability_down_deg",
    "repeatability_deg",
)


class PositioningInputError(ValueError):
    """A positioning run the standard cannot evaluate; `field` names the offending input."""

    def __init__(self, field: str, message: str, line: int | None = None) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message
        self.line = line


@dataclass(frozen=True)
class PositioningEvaluation:
    """Result of `evaluate`: axis figures (FIGURE_KEYS) and per-target rows (PER_TARGET_KEYS)."""

    targets_deg: tuple[float, ...]
    runs_up: int
    runs_down: int
    figures: dict[str, float]
    per_target: tuple[dict[str, float], ...]


# --- per-position terms -------------------------------------------------------------------------


def mean_unidirectional_deviation(runs_deg: np.ndarray) -> np.ndarray:
    """x̄_i↑ or x̄_i↓ = (1/n) Σ_j x_ij — ISO 230-2:2014, 3.10, mean unidirectional positional
    deviation at a position. `runs_deg` has shape (n, m); returns shape (m,)."""
    return np.mean(np.asarray(runs_deg, dtype=float), axis=0)


def mean_bidirectional_deviation(mean_up_deg: np.ndarray, mean_down_deg: np.ndarray) -> np.ndarray:
    """x̄_i = (x̄_i↑ + x̄_i↓) / 2 — ISO 230-2:2014, 3.11, mean bidirectional positional deviation
    at a position."""
    return (np.asarray(mean_up_deg, dtype=float) + np.asarray(mean_down_deg, dtype=float)) / 2.0


def reversal_value_at_positions(mean_up_deg: np.ndarray, mean_down_deg: np.ndarray) -> np.ndarray:
    """B_i = x̄_i↑ − x̄_i↓ (signed) — ISO 230-2:2014, 3.12, reversal value at a position."""
    return np.asarray(mean_up_deg, dtype=float) - np.asarray(mean_down_deg, dtype=float)


def repeatability_standard_uncertainty(runs_deg: np.ndarray) -> np.ndarray:
    """s_i↑ or s_i↓ = sqrt( Σ_j (x_ij − x̄_i)² / (n − 1) ) — ISO 230-2:2014, 3.15, estimator for
    unidirectional axis repeatability standard uncertainty at a position (n − 1 denominator)."""
    return np.std(np.asarray(runs_deg, dtype=float), axis=0, ddof=1)


def unidirectional_repeatability_at_positions(s_deg: np.ndarray) -> np.ndarray:
    """R_i↑ = 4 s_i↑ (and R_i↓ = 4 s_i↓) — ISO 230-2:2014, 3.16, unidirectional positioning
    repeatability at a position (2 k s with k = 2)."""
    return 2.0 * COVERAGE_FACTOR * np.asarray(s_deg, dtype=float)


def bidirectional_repeatability_at_positions(
    s_up_deg: np.ndarray, s_down_deg: np.ndarray, reversal_deg: np.ndarray
) -> np.ndarray:
    """R_i = max(2 s_i↑ + 2 s_i↓ + |B_i|; R_i↑; R_i↓) — ISO 230-2:2014, 3.17, bidirectional
    positioning repeatability at a position."""
    s_up = np.asarray(s_up_deg, dtype=float)
    s_down = np.asarray(s_down_deg, dtype=float)
    combined = COVERAGE_FACTOR * (s_up + s_down) + np.abs(np.asarray(reversal_deg, dtype=float))
    return np.maximum.reduce(
        [
            combined,
            unidirectional_repeatability_at_positions(s_up),
            unidirectional_repeatability_at_positions(s_down),
        ]
    )


# --- axis figures --------------------------------------------------------------------------------


def reversal_value_of_axis(reversal_deg: np.ndarray) -> float:
    """B = max |B_i| — ISO 230-2:2014, 3.13, reversal value of an axis."""
    return float(np.max(np.abs(np.asarray(reversal_deg, dtype=float))))


def mean_reversal_value_of_axis(reversal_deg: np.ndarray) -> float:
    """B̄ = (1/m) Σ_i B_i (signed) — ISO 230-2:2014, 3.14, mean reversal value of an axis."""
    return float(np.mean(np.asarray(reversal_deg, dtype=float)))


def unidirectional_repeatability_of_axis(repeatability_at_positions_deg: np.ndarray) -> float:
    """R↑ = max R_i↑ (and R↓ = max R_i↓) — ISO 230-2:2014, 3.18, unidirectional positioning
    repeatability of an axis."""
    return float(np.max(np.asarray(repeatability_at_positions_deg, dtype=float)))


def bidirectional_repeatability_of_axis(repeatability_at_positions_deg: np.ndarray) -> float:
    """R = max R_i — ISO 230-2:2014, 3.19, bidirectional positioning repeatability of an axis."""
    return float(np.max(np.asarray(repeatability_at_positions_deg, dtype=float)))


def unidirectional_systematic_deviation(mean_deg: np.ndarray) -> float:
    """E↑ = max x̄_i↑ − min x̄_i↑ (and E↓ likewise) — ISO 230-2:2014, 3.20, unidirectional
    systematic positional deviation of an axis."""
    values = np.asarray(mean_deg, dtype=float)
    return float(np.max(values) - np.min(values))


def bidirectional_systematic_deviation(mean_up_deg: np.ndarray, mean_down_deg: np.ndarray) -> float:
    """E = max(x̄_i↑; x̄_i↓) − min(x̄_i↑; x̄_i↓) — ISO 230-2:2014, 3.21, bidirectional systematic
    positional deviation of an axis."""
    both = np.concatenate([np.asarray(mean_up_deg, float), np.asarray(mean_down_deg, float)])
    return float(np.max(both) - np.min(both))


def mean_bidirectional_deviation_range(mean_bidirectional_deg: np.ndarray) -> float:
    """M = max x̄_i − min x̄_i — ISO 230-2:2014, 3.22, range of the mean bidirectional positional
    deviation of an axis."""
    values = np.asarray(mean_bidirectional_deg, dtype=float)
    return float(np.max(values) - np.min(values))


def unidirectional_accuracy(mean_deg: np.ndarray, s_deg: np.ndarray) -> float:
    """A↑ = max(x̄_i↑ + 2 s_i↑) − min(x̄_i↑ − 2 s_i↑) (and A↓ likewise) — ISO 230-2:2014, 3.23,
    unidirectional accuracy of positioning of an axis."""
    mean = np.asarray(mean_deg, dtype=float)
    band = COVERAGE_FACTOR * np.asarray(s_deg, dtype=float)
    return float(np.max(mean + band) - np.min(mean - band))


def bidirectional_accuracy(
    mean_up_deg: np.ndarray, s_up_deg: np.ndarray, mean_down_deg: np.ndarray, s_down_deg: np.ndarray
) -> float:
    """A = max(x̄_i↑ + 2 s_i↑; x̄_i↓ + 2 s_i↓) − min(x̄_i↑ − 2 s_i↑; x̄_i↓ − 2 s_i↓) —
    ISO 230-2:2014, 3.24, bidirectional accuracy of positioning of an axis."""
    up = np.asarray(mean_up_deg, dtype=float)
    down = np.asarray(mean_down_deg, dtype=float)
    band_up = COVERAGE_FACTOR * np.asarray(s_up_deg, dtype=float)
    band_down = COVERAGE_FACTOR * np.asarray(s_down_deg, dtype=float)
    upper = max(np.max(up + band_up), np.max(down + band_down))
    lower = min(np.min(up - band_up), np.min(down - band_down))
    return float(upper - lower)


# --- validation and the whole evaluation ---------------------------------------------------------


def _as_targets(targets_deg: Sequence[float] | np.ndarray) -> np.ndarray:
    try:
        targets = np.asarray(targets_deg, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PositioningInputError("targets_deg", "must be a list of numbers") from exc
    if targets.ndim != 1:
        raise PositioningInputError("targets_deg", "must be a flat list of target positions")
    if targets.size < 2:
        raise PositioningInputError("targets_deg", "at least 2 target positions are needed")
    if not np.all(np.isfinite(targets)):
        raise PositioningInputError("targets_deg", "target positions must be finite")
    steps = np.diff(targets)
    if np.any(steps == 0):
        duplicate = float(targets[1:][steps == 0][0])
        raise PositioningInputError("targets_deg", f"duplicate target position {duplicate:g}")
    if np.any(steps < 0):
        raise PositioningInputError("targets_deg", "target positions must be strictly increasing")
    return targets


def _as_runs(field: str, runs: Sequence[Sequence[float]] | np.ndarray, m: int) -> np.ndarray:
    if not isinstance(runs, np.ndarray):
        try:
            rows = [list(row) for row in runs]
        except TypeError as exc:
            raise PositioningInputError(
                field, "must be a 2-D table: a list of runs, each a list of numbers"
            ) from exc
        lengths = {len(row) for row in rows}
        if len(lengths) > 1:
            raise PositioningInputError(
                field, f"ragged runs: run lengths {sorted(lengths)} differ; every run needs {m}"
            )
        runs = rows
    try:
        array = np.asarray(runs, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PositioningInputError(field, "runs must hold numbers only") from exc
    if array.ndim != 2:
        raise PositioningInputError(field, "must be a 2-D table: one row per run")
    n_runs, length = array.shape
    if n_runs < 2:
        raise PositioningInputError(
            field, f"{n_runs} run(s); the standard needs at least 2 per direction (normally 5)"
        )
    if length != m:
        raise PositioningInputError(
            field, f"each run has {length} deviations but there are {m} targets"
        )
    if not np.all(np.isfinite(array)):
        raise PositioningInputError(field, "deviations must be finite (no NaN or infinity)")
    return array


def evaluate(
    targets_deg: Sequence[float] | np.ndarray,
    forward: Sequence[Sequence[float]] | np.ndarray,
    backward: Sequence[Sequence[float]] | np.ndarray,
) -> PositioningEvaluation:
    """Evaluate a positioning run per ISO 230-2:2014, 3.10 to 3.24.

    `forward` (↑) and `backward` (↓) hold deviations x_ij in degrees, shape (n, m), each run
    aligned to the strictly increasing `targets_deg` (m,). Raises PositioningInputError.
    """
    targets = _as_targets(targets_deg)
    up = _as_runs("forward", forward, targets.size)
    down = _as_runs("backward", backward, targets.size)

    mean_up = mean_unidirectional_deviation(up)
    mean_down = mean_unidirectional_deviation(down)
    mean_bi = mean_bidirectional_deviation(mean_up, mean_down)
    reversal = reversal_value_at_positions(mean_up, mean_down)
    s_up = repeatability_standard_uncertainty(up)
    s_down = repeatability_standard_uncertainty(down)
    r_up = unidirectional_repeatability_at_positions(s_up)
    r_down = unidirectional_repeatability_at_positions(s_down)
    r_bi = bidirectional_repeatability_at_positions(s_up, s_down, reversal)

    figures = {
        "accuracy_deg": bidirectional_accuracy(mean_up, s_up, mean_down, s_down),
        "accuracy_up_deg": unidirectional_accuracy(mean_up, s_up),
        "accuracy_down_deg": unidirectional_accuracy(mean_down, s_down),
        "reversal_value_deg": reversal_value_of_axis(reversal),
        "mean_reversal_value_deg": mean_reversal_value_of_axis(reversal),
        "repeatability_deg": bidirectional_repeatability_of_axis(r_bi),
        "repeatability_up_deg": unidirectional_repeatability_of_axis(r_up),
        "repeatability_down_deg": unidirectional_repeatability_of_axis(r_down),
        "systematic_deviation_deg": bidirectional_systematic_deviation(mean_up, mean_down),
        "systematic_deviation_up_deg": unidirectional_systematic_deviation(mean_up),
        "systematic_deviation_down_deg": unidirectional_systematic_deviation(mean_down),
        "mean_bidirectional_range_deg": mean_bidirectional_deviation_range(mean_bi),
    }
    columns = (targets, mean_up, mean_down, mean_bi, reversal, s_up, s_down, r_up, r_down, r_bi)
    per_target = tuple(
        {key: float(column[i]) for key, column in zip(PER_TARGET_KEYS, columns, strict=True)}
        for i in range(targets.size)
    )
    return PositioningEvaluation(
        targets_deg=tuple(float(t) for t in targets),
        runs_up=int(up.shape[0]),
        runs_down=int(down.shape[0]),
        figures=figures,
        per_target=per_target,
    )


# --- CSV ---------------------------------------------------------------------------------------

_DIRECTIONS = {
    "up": 1,
    "forward": 1,
    "fwd": 1,
    "+": 1,
    "↑": 1,
    "down": -1,
    "backward": -1,
    "bwd": -1,
    "-": -1,
    "↓": -1,
}


def _csv_number(text: str, what: str, line: int) -> float:
    try:
        value = float(text)
    except ValueError:
        raise PositioningInputError(
            "csv", f"line {line}: {what} {text!r} is not a number", line
        ) from None
    if not math.isfinite(value):
        raise PositioningInputError("csv", f"line {line}: {what} must be finite", line)
    return value


def parse_positioning_csv(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Parse rows `target,run,direction,deviation` into (targets_deg, forward, backward).

    The header row is optional; blank lines and lines starting with '#' are skipped. Direction
    accepts up/down, forward/backward, +/-, ↑/↓ (case-insensitive). Runs keep the order in which
    they first appear in each direction. Every run must give exactly one deviation per target.
    Errors are PositioningInputError with field "csv" and, where a line is at fault, `.line`.
    """
    samples: dict[int, dict[str, dict[float, float]]] = {1: {}, -1: {}}
    targets: set[float] = set()
    first_data_seen = False
    # splitlines() ends a line at LF, CRLF and a lone CR alike (old Mac exports); the csv module
    # refuses a bare CR inside what it takes for one line.
    for line_no, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [cell.strip() for cell in row]
        if not cells or all(cell == "" for cell in cells) or cells[0].startswith("#"):
            continue
        if len(cells) != 4:
            raise PositioningInputError(
                "csv", f"line {line_no}: expected 4 columns target,run,direction,deviation", line_no
            )
        if not first_data_seen:
            first_data_seen = True
            try:
                float(cells[0])
            except ValueError:
                continue  # header row
        target = _csv_number(cells[0], "target", line_no)
        run = cells[1]
        if run == "":
            raise PositioningInputError("csv", f"line {line_no}: run is empty", line_no)
        direction = _DIRECTIONS.get(cells[2].lower())
        if direction is None:
            raise PositioningInputError(
                "csv",
                f"line {line_no}: direction {cells[2]!r} is not one of up/down, forward/backward,"
                " +/-, ↑/↓",
                line_no,
            )
        deviation = _csv_number(cells[3], "deviation", line_no)
        run_values = samples[direction].setdefault(run, {})
        if target in run_values:
            raise PositioningInputError(
                "csv", f"line {line_no}: run {run!r} repeats target {target:g}", line_no
            )
        run_values[target] = deviation
        targets.add(target)
    if not targets:
        raise PositioningInputError("csv", "no data rows")
    ordered_targets = sorted(targets)
    tables = []
    for direction, field in ((1, "forward"), (-1, "backward")):
        rows = []
        for run, values in samples[direction].items():
            missing = [t for t in ordered_targets if t not in values]
            if missing:
                raise PositioningInputError(
                    field, f"run {run!r} has no deviation for target {missing[0]:g}"
                )
            rows.append([values[t] for t in ordered_targets])
        tables.append(np.asarray(rows, dtype=float).reshape(len(rows), len(ordered_targets)))
    return np.asarray(ordered_targets, dtype=float), tables[0], tables[1]
