"""The Markdown formatting every summary table shares: numbers, tables, and the metric columns the tables show."""

from __future__ import annotations

from collections.abc import Sequence

#: the WildHOI-protocol columns: (metric key, header)
_MAIN_COLS = (
    ("wildhoi_smpl_cm", "SMPL (cm)"),
    ("wildhoi_object_cm", "Obj. (cm)"),
    ("rotation_deg", "Rot. (deg)"),
    ("translation_cm", "Transl. (cm)"),
)
#: the BEHAVE-protocol columns: (metric key, header)
_BEHAVE_COLS = (("behave_smpl_cm", "SMPL (cm)"), ("behave_object_cm", "Obj. (cm)"))


def _fmt(x: float) -> str:
    """A number as the tables print it: two decimals."""
    return f"{x:.2f}"


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A Markdown table's lines: the header, its rule, then a line per row (each cell through ``str``)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines
