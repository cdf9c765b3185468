"""Files of a results folder: written atomically, read back as JSON, write errors named.

Every file is written to a temporary name in its folder and moved into place with
``os.replace``, so readers see a whole file or none. A write that fails (a full disk, an
I/O error, no permission) removes its temporary file and raises ``WriteError``, one line
naming the path and the errno.
"""

from __future__ import annotations

import errno
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from phbench.errors import PhbenchError


class WriteError(PhbenchError):
    """A file of a results folder could not be written."""


def os_error_text(error: OSError) -> str:
    """``ENOSPC (errno 28): No space left on device``, or the error's first line."""
    if error.errno in errno.errorcode:
        return f"{errno.errorcode[error.errno]} (errno {error.errno}): {error.strerror}"
    return str(error).splitlines()[0] if str(error) else type(error).__name__


@contextmanager
def writing(path: Path) -> Iterator[None]:
    """Turn an OSError of the block, which writes ``path``, into a WriteError naming it."""
    try:
        yield
    except OSError as error:
        raise WriteError(f"{path}: cannot write ({os_error_text(error)})") from error


def write_atomically(path: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(temporary)`` on a temporary file beside ``path``, then move it there."""
    with writing(path):
        descriptor, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(descriptor)
        temporary = Path(name)
        try:
            write(temporary)
            os.replace(temporary, path)
        except BaseException:
            temporary.unlink(missing_ok=True)
            raise


def write_json(path: Path, value: Any) -> None:
    write_atomically(path, lambda temporary: temporary.write_text(json.dumps(value, indent=1)))


def read_json(path: Path) -> Any:
    """The value of a UTF-8 JSON file; a one-line error naming it when it cannot be read."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise PhbenchError(f"{path}: cannot read ({error.strerror or error})") from None
    except ValueError as error:
        raise PhbenchError(f"{path}: not JSON text ({error})") from None
