"""Input files read defensively: UTF-8 text, YAML and ``.npz`` archives.

Every reader raises a one-line ``PhbenchError`` naming the file and the problem: missing, a
directory, unreadable, not UTF-8, not YAML, not an ``.npz`` archive, truncated or holding
pickled objects (archives are read with ``np.load(allow_pickle=False)``, every array at
once, so that a damaged member is found here and not where it is used).
"""

from __future__ import annotations

import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from phbench.errors import PhbenchError

NPZ_ERRORS = (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error)


def check_file(path: Path, what: str) -> None:
    """An error unless ``path`` is an existing file (``what``: e.g. ``config``)."""
    if path.is_dir():
        raise PhbenchError(f"{path}: a directory, not a {what} file")
    if not path.exists():
        raise PhbenchError(f"{path}: no such {what} file")


def read_text(path: Path, what: str) -> str:
    """The UTF-8 text of a file."""
    path = Path(path)
    check_file(path, what)
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as error:
        raise PhbenchError(
            f"{path}: not UTF-8 text (byte {error.start}: {error.reason}); save the {what} as UTF-8"
        ) from None
    except OSError as error:
        raise PhbenchError(f"{path}: cannot read ({error.strerror or error})") from None


def read_yaml(path: Path, what: str) -> Any:
    """The value of a UTF-8 YAML file, by ``yaml.safe_load``; a syntax error names its line."""
    text = read_text(path, what)
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
        problem = getattr(error, "problem", None) or "invalid YAML"
        raise PhbenchError(f"{path}{where}: YAML syntax error: {problem}") from None


def read_npz(path: Path, what: str) -> dict[str, np.ndarray]:
    """Every array of an ``.npz`` archive, by name, read without pickles."""
    path = Path(path)
    check_file(path, what)
    try:
        archive = np.load(path, allow_pickle=False)
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise PhbenchError(f"{path}: a single .npy array, not a {what} file (.npz)")
        with archive:
            return {name: archive[name] for name in archive.files}
    except NPZ_ERRORS as error:
        text = str(error).splitlines()[0] if str(error) else type(error).__name__
        if "pickled" in text or "Object arrays" in text:
            text = "holds pickled objects or is not an .npz archive"
        raise PhbenchError(f"{path}: not a readable {what} file ({text})") from None


def array_of(
    arrays: dict[str, np.ndarray], key: str, ndim: int | None, path: Path, what: str
) -> Any:
    """``arrays[key]``: an array of numbers (of ``ndim`` dimensions unless None), else an
    error naming the file and the array."""
    if key not in arrays:
        raise PhbenchError(f"{path}: not a {what} file (no array {key!r})")
    value = arrays[key]
    if value.dtype.kind not in "biuf" or ndim not in (None, value.ndim):
        expected = "numbers" if ndim is None else f"{ndim}-d numbers"
        raise PhbenchError(
            f"{path}: array {key!r} is {value.dtype} of shape {value.shape}, expected {expected}"
        )
    return value


def text_of(arrays: dict[str, np.ndarray], key: str, path: Path, what: str) -> str:
    """``arrays[key]`` as text: a 0-d string array, else an error naming it."""
    if key not in arrays:
        raise PhbenchError(f"{path}: not a {what} file (no array {key!r})")
    value = arrays[key]
    if value.dtype.kind != "U" or value.ndim != 0:
        raise PhbenchError(
            f"{path}: array {key!r} is {value.dtype} of shape {value.shape}, expected a string"
        )
    return str(value[()])
