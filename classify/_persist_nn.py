"""Model files for :class:`~classify.TSNN`: a JSON description plus a ``.npz``, never pickle.

The JSON holds the schema, its version, the network's parameters and scalar fitted
state, any extra metadata of the caller (e.g. a detector's parameters), the name of the
array file and its SHA-256, so a tampered or missing array file is detected on load.
Both files are written atomically (temporary file in the same folder, then rename).
"""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from flightdata import ModelFileError
from flightdata._atomic import atomic_write

from ._bayes_mlp import TSNN

__all__ = ["TSNN_SCHEMA", "TSNN_SCHEMA_VERSION", "save_tsnn", "load_tsnn"]

#: Identifies the file kind.
TSNN_SCHEMA = "multirotor-fdi/tsnn"
#: Bumped whenever the layout changes; :func:`load_tsnn` refuses other versions.
TSNN_SCHEMA_VERSION = 1


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v


def save_tsnn(clf: TSNN, path: str | Path, extra: dict[str, Any] | None = None) -> Path:
    """Write a fitted TSNN to ``path`` (JSON) and ``path.with_suffix(".npz")``.

    Parameters
    ----------
    clf : TSNN
        A fitted network.
    path : str or Path
        The JSON file to write (its folder must exist).
    extra : dict, optional
        JSON-serialisable metadata stored under ``"extra"`` (returned by :func:`load_tsnn`).

    Returns
    -------
    Path
        The JSON path.
    """
    path = Path(path)
    state = clf.get_state()
    buf = io.BytesIO()
    np.savez(buf, **state["arrays"])
    blob = buf.getvalue()
    npz = path.with_suffix(".npz")
    doc = {
        "schema": TSNN_SCHEMA,
        "schema_version": TSNN_SCHEMA_VERSION,
        "meta": _jsonable(state["meta"]),
        "extra": _jsonable(extra or {}),
        "arrays": npz.name,
        "arrays_sha256": hashlib.sha256(blob).hexdigest(),
    }
    atomic_write(npz, blob)
    atomic_write(path, json.dumps(doc, indent=1, sort_keys=True))
    return path


def load_tsnn(path: str | Path) -> tuple[TSNN, dict[str, Any]]:
    """Read a network written by :func:`save_tsnn`.

    Parameters
    ----------
    path : str or Path
        The JSON file.

    Returns
    -------
    (TSNN, dict)
        The fitted network and the ``extra`` metadata.

    Raises
    ------
    ModelFileError
        If a file is missing or unreadable, of another schema or version, or the array
        file does not match its recorded SHA-256.
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ModelFileError(f"cannot read TSNN model file {str(path)!r}: {exc}") from None
    if doc.get("schema") != TSNN_SCHEMA or doc.get("schema_version") != TSNN_SCHEMA_VERSION:
        raise ModelFileError(
            f"{str(path)!r} is not a {TSNN_SCHEMA} file of version {TSNN_SCHEMA_VERSION} "
            f"(found schema {doc.get('schema')!r}, version {doc.get('schema_version')!r}); "
            "re-save the model with this version"
        )
    npz = path.parent / str(doc.get("arrays", ""))
    try:
        blob = npz.read_bytes()
    except OSError as exc:
        raise ModelFileError(
            f"array file {str(npz)!r} of {str(path)!r} is missing: {exc}; keep the .npz "
            "beside the .json"
        ) from None
    if hashlib.sha256(blob).hexdigest() != doc.get("arrays_sha256"):
        raise ModelFileError(
            f"array file {str(npz)!r} does not match the SHA-256 recorded in {str(path)!r}; "
            "it was modified or belongs to another model"
        )
    with np.load(io.BytesIO(blob), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    return TSNN.from_state(doc["meta"], arrays), dict(doc.get("extra", {}))
