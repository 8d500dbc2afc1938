"""Edit saved model files the way a user (or a careless script) might, for the tests.

``edit_json`` changes the JSON document; with ``rehash=True`` it also recomputes every
file hash and the integrity record, as a deliberate editor who read docs/model-files.md
could, so that what is tested is the content validation behind the hashes.
"""

from __future__ import annotations

import hashlib
import json
import pickle
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from flightdata._modelfile import seal


def read_doc(path: Path) -> dict[str, Any]:
    return json.loads(Path(path).read_text(encoding="utf-8"))


def rehash(doc: dict[str, Any], folder: Path) -> dict[str, Any]:
    for entry in doc.get("files", {}).values():
        target = folder / str(entry.get("name"))
        if target.is_file():
            entry["sha256"] = hashlib.sha256(target.read_bytes()).hexdigest()
    return seal(doc)


def edit_json(path: Path, change: Callable[[dict], Any], *, rehash_all: bool = False) -> None:
    path = Path(path)
    doc = read_doc(path)
    change(doc)
    if rehash_all:
        doc = rehash(doc, path.parent)
    path.write_text(json.dumps(doc, indent=1), encoding="utf-8")


def edit_arrays(path: Path, change: Callable[[dict], Any], *, rehash_all: bool = True) -> None:
    """Change the arrays of the model file ``path`` (its .npz), then re-hash."""
    npz = Path(path).with_suffix(".npz")
    with np.load(npz, allow_pickle=False) as z:
        arrays = {k: np.array(z[k]) for k in z.files}
    change(arrays)
    np.savez(npz, **arrays)
    edit_json(path, lambda d: None, rehash_all=rehash_all)


class Boom:
    """Unpickling this creates ``marker``: proof that a pickle was executed."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def plant_pickle(target: Path, marker: Path) -> None:
    Path(target).write_bytes(pickle.dumps(Boom(marker)))
