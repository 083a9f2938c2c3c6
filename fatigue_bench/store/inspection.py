"""What a lab found when it inspected the specimen after a run: where the failure began
and how it failed (ASTM E466 asks a report to state both), who inspected it and when.

``fatigue-bench inspect RUN`` states it; it is kept beside the run's own outputs, in
``inspection.json`` (the files the run wrote stay as it wrote them), and the report puts
it into the test record. Stating a field again replaces it; the others stay.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..profile.errors import InputError
from .files import read_regular, write_json_atomic

INSPECTION = "inspection.json"
#: the fields a lab states, as the test record names them
FIELDS = ("failure_location", "failure_mode_found", "inspected_by", "inspected_utc",
          "inspection_notes")  # fmt: skip
MAX_TEXT = 500


def read_inspection(run_dir: Path) -> dict:
    """The inspection stated for the run in ``run_dir`` (empty when none)."""
    path = Path(run_dir) / INSPECTION
    if not path.is_file():
        return {}
    try:
        data = json.loads(read_regular(path))
    except (OSError, ValueError) as exc:
        raise InputError.single(str(path), f"cannot be read: {exc}; state the inspection "
                                "again with fatigue-bench inspect") from None  # fmt: skip
    return {k: str(v) for k, v in data.items() if k in FIELDS} if isinstance(data, dict) else {}


def checked_text(option: str, text: str) -> str:
    """A stated field: one line of at most :data:`MAX_TEXT` characters, not empty."""
    text = text.strip()
    if not text or len(text) > MAX_TEXT or any(c in text for c in "\r\n\x00"):
        raise InputError.single(option, f"{text[:60]!r}: give one line of 1 to {MAX_TEXT} "
                                "characters")  # fmt: skip
    return text


def write_inspection(run_dir: Path, stated: dict) -> dict:
    """Merge ``stated`` into the run's inspection; the whole inspection now."""
    merged = {**read_inspection(run_dir), **{k: v for k, v in stated.items() if v}}
    write_json_atomic(Path(run_dir) / INSPECTION, {k: merged[k] for k in FIELDS if k in merged})
    return merged
