"""A finished run's table files checked against its completion marker.

The marker records, for every table, the file's size in bytes (``files``) and the SHA-256
of its bytes (``sha256``). A run is *damaged* when its marker is unreadable, or a table
file is missing, unreadable, or has another size or checksum than the marker records.
Markers written before checksums were recorded are checked by size, those written before
sizes by presence. Each file is hashed as a stream, in chunks.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

TABLE_SUFFIX = ".parquet"


@dataclass(frozen=True)
class Damage:
    """Why a finished run is damaged: the file at fault and what is wrong with it."""

    path: Path
    reason: str

    def __str__(self) -> str:
        return f"{self.path}: {self.reason}"


def table_path(folder: Path, name: str) -> Path:
    """The file of table ``name`` in a run folder."""
    return folder / f"{name}{TABLE_SUFFIX}"


def sha256(path: Path) -> str:
    """The SHA-256 of the file's bytes, read in chunks (hex)."""
    with path.open("rb") as handle:
        return hashlib.file_digest(handle, "sha256").hexdigest()


def file_records(folder: Path, names: list[str]) -> dict[str, dict[str, Any]]:
    """The marker's ``files`` (sizes) and ``sha256`` (checksums) of the tables ``names``."""
    paths = {name: table_path(folder, name) for name in names}
    return {
        "files": {name: path.stat().st_size for name, path in paths.items()},
        "sha256": {name: sha256(path) for name, path in paths.items()},
    }


def damage(folder: Path, marker_path: Path, marker: Any) -> Damage | None:
    """Why the run in ``folder`` with this marker (None: unreadable) is damaged, or None."""
    if not isinstance(marker, dict) or not isinstance(marker.get("status"), str):
        return Damage(marker_path, "not a readable completion marker")
    if not isinstance(marker.get("tables"), list):
        return Damage(marker_path, "not a readable completion marker")
    sizes, sums = marker.get("files", {}), marker.get("sha256", {})
    for name in marker["tables"]:
        path = table_path(folder, name)
        try:
            size = path.stat().st_size
            if name in sizes and size != sizes[name]:
                return Damage(path, f"{size} bytes, {sizes[name]} written")
            if name in sums and sha256(path) != sums[name]:
                return Damage(path, "checksum (SHA-256) differs from the one written")
        except FileNotFoundError:
            return Damage(path, "missing")
        except OSError as error:
            return Damage(path, f"unreadable ({error.strerror or error})")
    return None
