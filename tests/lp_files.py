"""An LP or MPS file as the model it holds, whatever the layout of the writer.

Tests compare models, not text: HiGHS's LP writer may change its spacing, term order or
empty sections between releases while the model stays the same. The file is read back
by HiGHS and reduced to names and numbers (rounded to 12 significant digits: writers
print floats with different precision).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any


def _number(x: float) -> float:
    if not math.isfinite(x) or abs(x) >= 1e30:
        return math.copysign(math.inf, x)
    return float(f"{x:.12g}")


@dataclass(frozen=True)
class FileModel:
    """The model in a file: objective, columns and rows, keyed by name."""

    maximise: bool
    offset: float
    objective: dict[str, float]
    columns: dict[str, tuple[float, float, bool]]  # name -> (lower, upper, integer)
    rows: dict[str, tuple[float, float, dict[str, float]]]  # name -> (lower, upper, terms)

    def differences(self, other: FileModel) -> list[str]:
        """What differs from ``other``, one line per difference (empty: the same model)."""
        out = []
        if (self.maximise, self.offset) != (other.maximise, other.offset):
            out.append(
                f"sense/offset {(self.maximise, self.offset)} != {(other.maximise, other.offset)}"
            )
        if self.objective != other.objective:
            out.append(f"objective {self.objective} != {other.objective}")
        for kind, mine, theirs in (
            ("column", self.columns, other.columns),
            ("row", self.rows, other.rows),
        ):
            for name in sorted(mine.keys() | theirs.keys()):
                if mine.get(name) != theirs.get(name):
                    out.append(f"{kind} {name}: {mine.get(name)} != {theirs.get(name)}")
        return out


def _silent_highs() -> Any:
    """A Highs object whose copyright banner (printed by the first one) is discarded."""
    import highspy

    saved = os.dup(1)
    try:
        with Path(os.devnull).open("w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    h.setOptionValue("output_flag", False)
    return h


def read_model_file(path: Path) -> FileModel:
    """Read an .lp or .mps file with HiGHS and return the model it holds."""
    import highspy

    h = _silent_highs()
    status = h.readModel(str(path))
    if status == highspy.HighsStatus.kError:
        raise ValueError(f"{path}: HiGHS could not read it")
    lp = h.getLp()
    names = list(lp.col_names_)
    integrality = list(lp.integrality_) or [highspy.HighsVarType.kContinuous] * lp.num_col_
    columns = {
        names[j]: (
            _number(lp.col_lower_[j]),
            _number(lp.col_upper_[j]),
            integrality[j] == highspy.HighsVarType.kInteger,
        )
        for j in range(lp.num_col_)
    }
    terms: list[dict[str, float]] = [{} for _ in range(lp.num_row_)]
    a = lp.a_matrix_
    if a.format_ != highspy.MatrixFormat.kColwise:
        raise ValueError(f"{path}: unexpected matrix format {a.format_}")
    for j in range(lp.num_col_):
        for k in range(a.start_[j], a.start_[j + 1]):
            terms[a.index_[k]][names[j]] = _number(a.value_[k])
    rows = {
        name: (_number(lp.row_lower_[i]), _number(lp.row_upper_[i]), terms[i])
        for i, name in enumerate(lp.row_names_)
    }
    objective = {names[j]: _number(c) for j, c in enumerate(lp.col_cost_) if c != 0}
    return FileModel(
        maximise=lp.sense_ == highspy.ObjSense.kMaximize,
        offset=_number(lp.offset_),
        objective=objective,
        columns=columns,
        rows=rows,
    )
