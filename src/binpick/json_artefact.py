"""Reading a JSON artefact that names its format (a detector, a scorer): one error per way it can be wrong."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from binpick.errors import DatasetError

__all__ = ["read_json_artefact"]


def read_json_artefact(path: Path, fmt: str, kind: str, make: str, again: str) -> dict[str, Any]:
    """The JSON object at ``path`` whose ``"format"`` is ``fmt``.

    Args:
        kind: what it is, for the messages (``"binpick HOG detector"``).
        make: how to make one (``"train and save a detector first"``), said when the file is missing.
        again: how to make it anew (``"save the detector again"``), said when it is unreadable or another format.

    Raises:
        DatasetError: missing, unreadable, not a JSON object, or of another format.
    """
    path = Path(path)
    try:
        info = json.loads(path.read_text())
    except FileNotFoundError:
        raise DatasetError(f"{path} does not exist: {make}") from None
    except (OSError, ValueError):
        raise DatasetError(f"{path} is unreadable: {again}") from None
    if not isinstance(info, dict) or info.get("format") != fmt:
        raise DatasetError(f"{path} is not a {kind} ({fmt}): {again}")
    return info
