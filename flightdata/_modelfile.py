"""Model files: one JSON document plus one ``.npz`` of arrays, integrity over the whole set.

Every persisted object of multirotor-fdi (:class:`~sysid.VARX`, :class:`~classify.TSNN`,
:class:`~classify.BPNet`, :class:`~classify.WaveletLSTM` and the learned detectors) is
written and read here, so the rules below hold for all of them (``docs/model-files.md``):

- **Layout.** ``NAME.json`` holds ``schema`` (e.g. ``"multirotor-fdi/varx"``, see
  :data:`SCHEMAS`), ``schema_version`` (an int), ``body`` (the model's parameters and
  scalar fitted state, plain JSON), ``files`` (the files it needs, by plain name in the
  same folder, each with its SHA-256) and ``integrity``. Arrays go to ``NAME.npz``
  (``np.savez``); a detector's parts are model files of their own, named in ``files``.
- **Integrity.** ``integrity.sha256`` is the SHA-256 of the canonical JSON of the whole
  document without it (sorted keys, no whitespace, UTF-8), so editing any value, a file
  name or a file hash is refused; ``integrity.fields`` holds a short hash of every leaf
  of ``body`` so that the message names the field that was edited. Each file named in
  ``files`` is checked against its SHA-256 before it is parsed.
- **References** are plain names (no ``/``, ``\\``, ``..``, absolute paths, links out of
  the folder); all of them are checked before any file is opened.
- **No pickle.** Arrays are read with ``np.load(allow_pickle=False)`` and must be numeric.
- **Atomic.** Array files are written first and the JSON last, each atomically
  (:mod:`flightdata._atomic`), so a JSON exists only once everything it names does.

The hashes detect accidental and naive edits; they are not signatures: whoever
recomputes them can make any file load. Loaders therefore validate the content too
(:class:`Field` specs, :meth:`ModelFile.arrays`): orders, shapes, finiteness, classes.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._atomic import atomic_write
from ._errors import ModelFileError
from ._modelfields import AnyJSON, Bool, Field, Int, Labels, Names, Real, Str, _Bad

__all__ = [
    "SCHEMAS",
    "ModelFile",
    "Field",
    "Int",
    "Real",
    "Str",
    "Bool",
    "Names",
    "Labels",
    "AnyJSON",
    "write_model",
    "read_model",
    "canonical_json",
    "seal",
]

#: Every model-file schema: id -> (current version, the class that loads it).
SCHEMAS: dict[str, tuple[int, str]] = {
    "multirotor-fdi/varx": (2, "sysid.VARX"),
    "multirotor-fdi/tsnn": (2, "classify.TSNN"),
    "multirotor-fdi/bpnet": (2, "classify.BPNet"),
    "multirotor-fdi/wavelet-lstm": (2, "classify.WaveletLSTM"),
    "multirotor-fdi/tsnn-detector": (2, "detect.TSNNDetector"),
    "multirotor-fdi/tsnn-improved-detector": (3, "detect.TSNNImprovedDetector"),
    "multirotor-fdi/wavelet-lstm-detector": (2, "detect.WaveletLSTMDetector"),
    "multirotor-fdi/bp-detector": (2, "detect.BPDetector"),
    "multirotor-fdi/statistical-detector": (1, "detect.load_detector"),
}

_TOP_KEYS = ("body", "files", "integrity", "schema", "schema_version")
_RESAVE = "re-save the model from its training run"


# --------------------------------------------------------------------------- hashing
def canonical_json(obj: Any) -> bytes:
    """The canonical bytes that are hashed: sorted keys, no whitespace, UTF-8, no NaN.

    The manifest hash is the SHA-256 of this form of the whole document with
    ``integrity.sha256`` left out (the field hashes are included).
    """
    return json.dumps(
        obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
    ).encode("utf-8")


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _leaves(obj: Any, prefix: str = "") -> dict[str, Any]:
    """Leaves of nested dicts by dotted path (lists are leaves)."""
    if isinstance(obj, dict) and obj:
        out: dict[str, Any] = {}
        for k, v in obj.items():
            out.update(_leaves(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: obj}


def _field_hashes(body: dict[str, Any]) -> dict[str, str]:
    return {k: _sha256(canonical_json(v))[:16] for k, v in _leaves(body).items()}


def seal(doc: dict[str, Any]) -> dict[str, Any]:
    """Return ``doc`` with its ``integrity`` record (field hashes and manifest hash) set.

    Used by :func:`write_model`; tests use it to re-hash an edited document, as a
    deliberate editor could.
    """
    doc = {k: v for k, v in doc.items() if k != "integrity"}
    doc["integrity"] = {"fields": _field_hashes(doc.get("body", {}))}
    doc["integrity"]["sha256"] = _sha256(canonical_json(doc))
    return doc


# --------------------------------------------------------------------------- writing
def _jsonable(v: Any, where: str) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x, f"{where}.{k}") for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x, where) for x in v]
    if isinstance(v, np.ndarray):
        raise TypeError(f"{where} is an array; pass it in arrays=, not in the JSON body")
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return "NaN" if math.isnan(v) else ("Infinity" if v > 0 else "-Infinity")
    if v is None or isinstance(v, bool | int | float | str):
        return v
    raise TypeError(f"{where} = {v!r} ({type(v).__name__}) cannot be stored in a model file")


def write_model(
    path: str | Path,
    schema: str,
    body: Mapping[str, Any],
    *,
    arrays: Mapping[str, np.ndarray] | None = None,
    parts: Mapping[str, tuple[str | Path, Any]] | None = None,
) -> Path:
    """Write a model file: ``path`` (JSON) and, with ``arrays``, ``path.with_suffix('.npz')``.

    Parameters
    ----------
    path : str or Path
        The JSON file; ``.json`` is appended when the name has another suffix.
    schema : str
        One of :data:`SCHEMAS`; its current version is recorded.
    body : mapping
        Parameters and scalar fitted state: JSON values, numpy scalars, tuples; a
        non-finite float is stored as ``"NaN"``, ``"Infinity"`` or ``"-Infinity"``.
    arrays : mapping of str to ndarray, optional
        Numeric arrays, stored in the ``.npz`` (file role ``"arrays"``).
    parts : mapping of str to (path, object), optional
        Sub-models saved as model files of their own in the same folder (e.g. a
        detector's network): ``object.save(path)`` is called, then the file is recorded
        under its role by name and SHA-256.

    Returns
    -------
    Path
        The JSON path.

    Raises
    ------
    ModelFileError
        If the folder does not exist or a part would lie in another folder.
    TypeError
        If ``body`` holds a value JSON cannot store (raised before any file is written).

    Notes
    -----
    Order of writing: ``body`` is serialised first (so a bad value fails before any file
    exists), then the parts, the ``.npz`` and last the JSON, each file atomically: the
    JSON exists only once everything it names does, and an interrupted save leaves
    either the previous model or a set the loader refuses (mismatching hashes).
    """
    version = SCHEMAS[schema][0]
    path = Path(path)
    if path.suffix != ".json":
        path = path.with_name(path.name + ".json")
    if not path.parent.is_dir():
        raise ModelFileError(
            f"cannot save the model to {str(path)!r}: folder {str(path.parent)!r} does not "
            "exist; create it first"
        )
    plain = _jsonable(dict(body), "body")
    canonical_json(plain)
    files: dict[str, dict[str, str]] = {}
    for role, (part_path, obj) in (parts or {}).items():
        part_path = Path(part_path)
        if part_path.parent.resolve() != path.parent.resolve():
            raise ModelFileError(
                f"part {role!r} of {str(path)!r} would be {str(part_path)!r}, in another "
                "folder; the files of one model must share a folder"
            )
        written = Path(obj.save(part_path))
        files[role] = {"name": written.name, "sha256": _sha256(written.read_bytes())}
    blob = None
    if arrays is not None:
        buf = io.BytesIO()
        np.savez(buf, **{k: np.asarray(v) for k, v in arrays.items()})
        blob = buf.getvalue()
        files["arrays"] = {"name": path.with_suffix(".npz").name, "sha256": _sha256(blob)}
    doc = seal({"schema": schema, "schema_version": version, "body": plain, "files": files})
    text = json.dumps(doc, indent=1, sort_keys=True, ensure_ascii=False, allow_nan=False) + "\n"
    if blob is not None:
        atomic_write(path.with_suffix(".npz"), blob)
    atomic_write(path, text)
    return path


# --------------------------------------------------------------------------- reading
def _plain_name(name: Any) -> bool:
    if not isinstance(name, str) or not name or name in (".", ".."):
        return False
    if "/" in name or "\\" in name or "\0" in name or ":" in name:
        return False
    return not os.path.isabs(name) and Path(name).name == name


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    keys = [k for k, _ in pairs]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ValueError(f"duplicate key(s) {dup}")
    return dict(pairs)


def _reject_constant(name: str) -> None:
    raise ValueError(f"non-standard JSON constant {name}")


@dataclass(frozen=True)
class ModelFile:
    """A verified model file: its document and its arrays, read by :func:`read_model`.

    Attributes
    ----------
    path : Path
        The JSON file.
    schema : str
        Its schema id.
    body : dict
        The body, as stored (check it with :meth:`fields`).
    parts : dict of str to Path
        The model files it names (already checked against their SHA-256).
    """

    path: Path
    schema: str
    body: dict[str, Any]
    parts: dict[str, Path]
    _arrays: dict[str, np.ndarray]

    def error(self, message: str) -> ModelFileError:
        """A :class:`ModelFileError` naming this file, with what to do."""
        return ModelFileError(f"model file {str(self.path)!r}: {message}; {_RESAVE}")

    def fields(
        self, spec: Mapping[str, Field | Mapping[str, Any]], value: Any = None, where: str = ""
    ) -> dict[str, Any]:
        """Check ``value`` (default the body) against ``spec``; return the converted values.

        ``spec`` maps each key to a :class:`Field` or to a nested spec (a dict). Missing
        and unknown keys are named.

        Raises
        ------
        ModelFileError
            Naming the file, the field, what it must be and what it is.
        """
        value = self.body if value is None else value
        name = where or "body"
        if not isinstance(value, dict):
            raise self.error(f"{name!r} must be a JSON object, got {type(value).__name__}")
        missing = sorted(set(spec) - set(value))
        unknown = sorted(set(value) - set(spec))
        if missing or unknown:
            parts = []
            if missing:
                parts.append(f"lacks the key(s) {missing}")
            if unknown:
                parts.append(f"has unknown key(s) {unknown}")
            raise self.error(f"{name!r} {' and '.join(parts)}")
        out = {}
        for key, sub in spec.items():
            path = f"{where}.{key}" if where else key
            if isinstance(sub, Mapping):
                out[key] = self.fields(sub, value[key], path)
                continue
            try:
                out[key] = sub.check(value[key], path)
            except _Bad as exc:
                raise self.error(str(exc)) from None
        return out

    def arrays(
        self,
        shapes: Mapping[str, Sequence[int | None]],
        *,
        nonfinite: Sequence[str] = (),
        why: str = "",
    ) -> dict[str, np.ndarray]:
        """The arrays as float64, checked: exactly the names of ``shapes``, those shapes.

        Parameters
        ----------
        shapes : mapping of str to tuple
            Expected shape of every array (None: any length along that axis).
        nonfinite : sequence of str
            Arrays allowed to hold NaN or inf (diagnostics such as a training history);
            all others must be finite.
        why : str
            Where the shapes come from, for the message (e.g. ``"na=2, m=3"``).

        Raises
        ------
        ModelFileError
            Naming the array file and the missing, unknown, wrong-shape or non-finite array.
        """
        npz = self.path.with_suffix(".npz").name
        missing = sorted(set(shapes) - set(self._arrays))
        unknown = sorted(set(self._arrays) - set(shapes))
        if missing or unknown:
            raise self.error(
                f"array file {npz!r} lacks the array(s) {missing} and has unknown array(s) "
                f"{unknown}"
                if missing and unknown
                else f"array file {npz!r} "
                + (
                    f"lacks the array(s) {missing}"
                    if missing
                    else f"has unknown array(s) {unknown}"
                )
            )
        out = {}
        for key, shape in shapes.items():
            a = self._arrays[key]
            ok = a.ndim == len(shape) and all(s is None or s == d for s, d in zip(shape, a.shape))
            if not ok:
                want = tuple("any" if s is None else s for s in shape)
                because = f" ({why})" if why else ""
                raise self.error(
                    f"array {key!r} in {npz!r} has shape {a.shape}, expected {want}{because}"
                )
            a = a.astype(np.float64, copy=False)
            if key not in nonfinite and not np.isfinite(a).all():
                idx = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
                raise self.error(
                    f"array {key!r} in {npz!r} has a non-finite value ({a[idx]}) at index {idx}"
                )
            out[key] = a
        return out


def _read_json(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ModelFileError(
            f"model file {str(path)!r} does not exist; pass the path that save() returned"
        )
    try:
        text = path.read_bytes().decode("utf-8")
        doc = json.loads(text, object_pairs_hook=_no_duplicates, parse_constant=_reject_constant)
    except OSError as exc:
        raise ModelFileError(
            f"cannot read model file {str(path)!r} ({exc.strerror or exc}); check its permissions"
        ) from None
    except (UnicodeDecodeError, ValueError) as exc:
        raise ModelFileError(
            f"model file {str(path)!r} is not valid JSON ({exc}); it is damaged or not a "
            f"model file, {_RESAVE}"
        ) from None
    if not isinstance(doc, dict):
        raise ModelFileError(
            f"model file {str(path)!r} holds a JSON {type(doc).__name__}, not a model document"
        )
    return doc


#: Schema ids of the layouts before this module (version 1, hashes over the arrays only).
_OLD_SCHEMAS = ("multirotor-fdi/wavelet-detector",)


def _check_schema(path: Path, doc: dict[str, Any], schema: str) -> None:
    version, loader = SCHEMAS[schema]
    got, got_v = doc.get("schema"), doc.get("schema_version")
    if got == schema and got_v == version:
        return
    known = got in SCHEMAS or got in _OLD_SCHEMAS
    old_layout = ("model" in doc and isinstance(got, int)) or (
        known and isinstance(got_v, int) and got_v < SCHEMAS.get(got, (version,))[0]
    )
    if old_layout:
        raise ModelFileError(
            f"model file {str(path)!r} was saved by an older version of multirotor-fdi "
            f"(schema {doc.get('model', got)!r}, version {got_v if got_v is not None else got!r};"
            f" this version reads {schema!r} version {version}); {_RESAVE} with {loader}.save"
        )
    if got == schema:
        raise ModelFileError(
            f"model file {str(path)!r} has schema version {got_v!r}, this version of "
            f"multirotor-fdi reads version {version}; load it with the version that saved "
            f"it, or {_RESAVE}"
        )
    if not known:
        raise ModelFileError(
            f"{str(path)!r} is not a multirotor-fdi model file (schema {got!r}, expected "
            f"{schema!r}); pass the JSON file that {loader}.save wrote"
        )
    raise ModelFileError(
        f"model file {str(path)!r} holds a {got!r} model, expected {schema!r}; load it with "
        f"{SCHEMAS[got][1]}.load"
        if got in SCHEMAS
        else f"model file {str(path)!r} holds a {got!r} model, expected {schema!r}"
    )


def _check_integrity(path: Path, doc: dict[str, Any]) -> None:
    integ = doc.get("integrity")
    recorded = integ.get("sha256") if isinstance(integ, dict) else None
    fields = integ.get("fields") if isinstance(integ, dict) else None
    body = doc.get("body")
    unsealed = dict(doc)
    if isinstance(integ, dict):
        unsealed["integrity"] = {k: v for k, v in integ.items() if k != "sha256"}
    actual = _sha256(canonical_json(unsealed))
    if isinstance(fields, dict) and isinstance(body, dict):
        now = _field_hashes(body)
        edited = sorted(k for k in set(now) | set(fields) if now.get(k) != fields.get(k))
        if edited:
            shown = edited[:5] + (["..."] if len(edited) > 5 else [])
            raise ModelFileError(
                f"model file {str(path)!r}: field(s) {shown} do not match the hashes recorded "
                "when the model was saved: the file was edited afterwards; "
                f"{_RESAVE} instead of editing it"
            )
    if not isinstance(recorded, str) or not isinstance(fields, dict):
        raise ModelFileError(
            f"model file {str(path)!r} has no valid integrity record; it is damaged, {_RESAVE}"
        )
    # the manifest hash covers the whole document: schema, body, file names and hashes
    if actual != recorded:
        raise ModelFileError(
            f"model file {str(path)!r}: its manifest SHA-256 is {actual[:16]}..., but the "
            f"file records {recorded[:16]}...; the file list or integrity record was edited "
            f"after saving; {_RESAVE} instead of editing it"
        )


def _load_npz(path: Path, blob: bytes, owner: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as z:
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise ValueError("not an .npz archive")
            arrays = {k: np.array(z[k]) for k in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, AttributeError) as exc:
        raise ModelFileError(
            f"array file {str(path)!r} of {str(owner)!r} is not a readable .npz of numeric "
            f"arrays ({type(exc).__name__}: {exc}); pickles are never loaded; {_RESAVE}"
        ) from None
    bad = sorted(k for k, a in arrays.items() if a.dtype.kind not in "biuf")
    if bad:
        raise ModelFileError(
            f"array file {str(path)!r} of {str(owner)!r} holds non-numeric array(s) {bad}; "
            f"{_RESAVE}"
        )
    return arrays


def read_model(
    path: str | Path, schema: str, *, arrays: bool = False, parts: Sequence[str] = ()
) -> ModelFile:
    """Read and verify a model file written by :func:`write_model`.

    Checks, in order, before any value is used: the JSON parses (no duplicate keys, no
    NaN constants); the schema and its version; the field hashes and the manifest
    hash; the file references are plain names in the same folder (all of them, before
    any is opened); each referenced file's SHA-256; the ``.npz`` loads without pickle.

    Parameters
    ----------
    path : str or Path
        The JSON file.
    schema : str
        The expected schema id (:data:`SCHEMAS`).
    arrays : bool, default=False
        Whether the model has an ``.npz`` (file role ``"arrays"``).
    parts : sequence of str
        The roles of the model files it names (e.g. ``("classifier",)``).

    Returns
    -------
    ModelFile

    Raises
    ------
    ModelFileError
        Naming the file and the field, file or hash that does not match, and what to do.
    """
    path = Path(path)
    doc = _read_json(path)
    _check_schema(path, doc, schema)
    missing = sorted(set(_TOP_KEYS) - set(doc))
    unknown = sorted(set(doc) - set(_TOP_KEYS))
    if missing or unknown:
        raise ModelFileError(
            f"model file {str(path)!r} lacks the key(s) {missing} / has unknown key(s) "
            f"{unknown} at its top level; {_RESAVE}"
        )
    _check_integrity(path, doc)
    files, body = doc["files"], doc["body"]
    roles = (["arrays"] if arrays else []) + list(parts)
    if not isinstance(files, dict) or not isinstance(body, dict):
        raise ModelFileError(f"model file {str(path)!r}: 'files' and 'body' must be objects")
    if sorted(files) != sorted(roles):
        raise ModelFileError(
            f"model file {str(path)!r} names the files {sorted(files)}, expected {sorted(roles)}"
            f"; {_RESAVE}"
        )
    folder = path.parent
    targets: dict[str, tuple[Path, str]] = {}
    for role in roles:
        entry = files[role]
        name = entry.get("name") if isinstance(entry, dict) else None
        digest = entry.get("sha256") if isinstance(entry, dict) else None
        if not _plain_name(name):
            raise ModelFileError(
                f"model file {str(path)!r} refers to {name!r} for its {role!r} file; only a "
                "plain file name in the same folder is allowed (no '/', '\\', '..' or "
                f"absolute path), so it was not opened; {_RESAVE}"
            )
        target = folder / name
        if target.is_symlink() and target.resolve().parent != folder.resolve():
            raise ModelFileError(
                f"the {role!r} file {str(target)!r} of {str(path)!r} is a link out of its "
                "folder; it was not opened; keep the model's files together in one folder"
            )
        if not isinstance(digest, str):
            raise ModelFileError(f"model file {str(path)!r} records no SHA-256 for {name!r}")
        targets[role] = (target, digest)
    blobs: dict[str, bytes] = {}
    for role, (target, digest) in targets.items():
        if not target.is_file():
            raise ModelFileError(
                f"the {role!r} file {str(target)!r} named by {str(path)!r} does not exist; "
                "keep the files of a model together in one folder"
            )
        try:
            blob = target.read_bytes()
        except OSError as exc:
            raise ModelFileError(
                f"cannot read {str(target)!r} ({exc.strerror or exc}); check its permissions"
            ) from None
        actual = _sha256(blob)
        if actual != digest:
            raise ModelFileError(
                f"the {role!r} file {str(target)!r} has SHA-256 {actual[:16]}..., but "
                f"{str(path)!r} records {digest[:16]}...; one of the files was modified or "
                f"they come from different saves; {_RESAVE}"
            )
        blobs[role] = blob
    loaded = _load_npz(targets["arrays"][0], blobs["arrays"], path) if arrays else {}
    return ModelFile(
        path=path,
        schema=schema,
        body=body,
        parts={r: targets[r][0] for r in parts},
        _arrays=loaded,
    )
