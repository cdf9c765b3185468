"""Every input file read defensively: a config, a claims file, a docs page, a figure index,
a sweep record, a dataset and a model file that is not UTF-8, binary, truncated, of the
wrong type, a directory or missing gives one line naming the file, and exit 2 from the
command that reads it (the dataset and model readers have no command: their error)."""

from __future__ import annotations

import io
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from cli_runner import run_cli
from phbench_plugins.models.neural_ph import NeuralPH, NeuralPHSettings
from tiny_stores import build

from phbench.errors import PhbenchError
from phbench.learned_model import ModelChoice
from phbench.models import load_dataset, load_model, save_model

Make = Callable[[Path], None]
GARBAGE = bytes(range(256)) * 8


def npz(**arrays: object) -> Make:
    """Write these arrays as an ``.npz``."""
    return lambda path: np.savez(path, **arrays)


def raw(data: bytes) -> Make:
    return lambda path: path.write_bytes(data)


def truncated(make: Make) -> Make:
    """A good file cut to its first 100 bytes."""

    def write(path: Path) -> None:
        make(path)
        path.write_bytes(path.read_bytes()[:100])

    return write


def npy_bytes(array: np.ndarray) -> bytes:
    """One array in the ``.npy`` format (not an archive)."""
    buffer = io.BytesIO()
    np.save(buffer, array)
    return buffer.getvalue()


def model_file(path: Path) -> None:
    choice = ModelChoice(NeuralPH, NeuralPHSettings(mass_hidden=(2,)))
    save_model(path, "torsional", choice, {"mass_inv": []})


DATASET = {
    "t": np.zeros(3),
    "z": np.zeros((1, 3, 2)),
    "zdot": np.zeros((1, 3, 2)),
    "u": np.zeros((1, 3, 1)),
    "observation": np.asarray("momentum"),
}
SETTINGS = '{"mass_hidden": [2]}'
COMMON: dict[str, Make] = {
    "utf16": raw("name: x\n".encode("utf-16")),
    "binary": raw(GARBAGE),
    "directory": lambda path: path.mkdir(),
    "missing": lambda path: None,
}
#: reader -> its own bad files (beside ``COMMON``)
CASES: dict[str, dict[str, Make]] = {
    "config": {
        "truncated": raw(b"name: quick\nbase: {system: {name: planar"),
        "wrong-type": raw(b"- name: quick\n"),
    },
    "claims": {
        "truncated": raw(b"- kind: pending\n  claim: [a,"),
        "wrong-type": raw(b"kind: pending\n"),
    },
    "docs": {},
    "figures": {
        "truncated": raw(b'[{"kind": "phase", "png": '),
        "wrong-type": raw(b'{"png": "a.png"}'),
    },
    "sweep-record": {
        "truncated": raw(b'{"run_ids": ['),
        "wrong-type": raw(b'{"run_ids": "abc"}'),
    },
    "dataset": {
        "truncated": truncated(npz(**DATASET)),
        "missing-key": npz(**{k: v for k, v in DATASET.items() if k != "zdot"}),
        "wrong-type": npz(**DATASET | {"t": np.asarray(["0", "1", "2"])}),
        "wrong-shape": npz(**DATASET | {"z": np.zeros((3, 2))}),
        "shapes-disagree": npz(**DATASET | {"t": np.zeros(4)}),
        "pickled": npz(**DATASET | {"observation": np.asarray([{}], dtype=object)}),
        "npy": lambda path: path.write_bytes(npy_bytes(DATASET["t"])),
    },
    "model": {
        "truncated": truncated(model_file),
        "missing-key": npz(__settings__=np.asarray(SETTINGS)),
        "settings-not-json": npz(__settings__=np.asarray("{"), __system__=np.asarray("x")),
        "unknown-setting": npz(
            __settings__=np.asarray('{"spring": true, "width": 3}'), __system__=np.asarray("x")
        ),
        "wrong-type": npz(
            __settings__=np.asarray(SETTINGS), __system__=np.asarray("x"), w=np.asarray(["a"])
        ),
        "not-a-tree": npz(
            __settings__=np.asarray(SETTINGS),
            __system__=np.asarray("x"),
            **{"mass_inv/0/w": np.zeros(1), "mass_inv/2/w": np.zeros(1)},
        ),
    },
}
#: readers of files that may be absent (no figures drawn, no sweep recorded yet)
OPTIONAL = ("figures", "sweep-record")
FILE_NAMES = {
    "config": "sweep.yaml",
    "claims": "claims.yaml",
    "docs": "page.md",
    "figures": "figures.json",
    "sweep-record": "sweep.json",
    "dataset": "data.npz",
    "model": "model.npz",
}


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished tiny simulate sweep, copied for each test that damages one of its files."""
    return build("simulate", tmp_path_factory.mktemp("bad-files"))


def command(reader: str, path: Path, store: Path) -> list[str] | None:
    """The command line that reads ``path`` as ``reader`` (None: a library reader)."""
    if reader == "config":
        return ["validate", str(path)]
    if reader == "claims":
        page = path.parent / "claims.md"
        page.write_text(f"<!-- phbench claims {path.name} -->\n<!-- /phbench -->\n")
        return ["docs", "--check", "--root", str(path.parent), str(page)]
    if reader == "docs":
        return ["docs", "--check", "--root", str(path.parent), str(path)]
    if reader == "figures":
        out = path.parent / "report"
        return ["report", str(store), "--figures", str(path.parent), "--out", str(out)]
    if reader == "sweep-record":
        return ["summary", str(path.parent)]
    return None


def read(reader: str, path: Path, store: Path) -> tuple[int, str]:
    """(exit status, error output) of reading ``path`` as ``reader``."""
    argv = command(reader, path, store)
    if argv is None:
        try:
            (load_dataset if reader == "dataset" else load_model)(path)
        except PhbenchError as error:
            return 2, f"error: {error}\n"
        return 0, ""
    result = run_cli(*argv)
    return result.returncode, result.stderr


@pytest.mark.parametrize(
    ("reader", "case"),
    [
        (reader, case)
        for reader, own in CASES.items()
        for case in [*COMMON, *own]
        if not (case == "missing" and reader in OPTIONAL)
    ],
)
def test_a_bad_input_file_is_one_line_naming_it(
    reader: str, case: str, store: Path, tmp_path: Path
) -> None:
    folder = tmp_path / "in"
    if reader == "sweep-record":
        shutil.copytree(store, folder)
        (folder / "sweep.json").unlink()
    folder.mkdir(exist_ok=True)
    path = folder / FILE_NAMES[reader]
    (CASES[reader] | COMMON)[case](path)
    status, err = read(reader, path, store)
    assert status == 2, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert str(path) in lines[0], lines[0]
