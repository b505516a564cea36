"""Files written whole: each appears under its name only once it is complete (a temporary name
beside it, renamed at the end), so an interrupted run never leaves a half-written output in place
of a finished one. JSON, CSV (rows or records), NPZ, text, matplotlib figures and images. A write
that fails (a full disk, a file size limit) is an ``OutputError`` naming the file and the cause,
and leaves the file it would have replaced as it was."""
import csv
from contextlib import contextmanager
import json
import os
from pathlib import Path

import numpy as np

from tmps import faults
from tmps.errors import OutputError, cause_of


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path`` (same suffix, so writers pick the same format); it is
    renamed to ``path`` when the block succeeds and removed when it fails. An OSError in the block
    or the rename is an OutputError naming ``path``."""
    path = Path(path)
    tmp = partial_path(path)
    try:
        yield tmp
        faults.reach(f"write:{path.name}", tmp)
        sync(tmp)
        tmp.replace(path)
        sync_folder(path.parent)
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError(path, cause_of(exc, path)) from exc
    finally:
        tmp.unlink(missing_ok=True)


def sync(path: Path) -> None:
    """Flush ``path``'s bytes to the disk before it is renamed, so that the rename cannot land
    before the data (a power cut then leaves the old file or the whole new one)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def sync_folder(folder: Path) -> None:
    """Flush a folder's entries after a rename in it, so that the rename itself is kept."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # a folder that cannot be opened (not on every system)
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


PARTIAL = ".partial"  # the temporary files: .NAME.partial.SUFFIX, beside the file they become


def partial_path(path: Path) -> Path:
    path = Path(path)
    return path.with_name(f".{path.stem}{PARTIAL}{path.suffix}")


def remove_partials(folder: Path) -> int:
    """Remove the temporary files a killed run left in ``folder`` and its ``vtk/``; returns how many."""
    removed = 0
    for sub in (Path(folder), Path(folder) / "vtk"):
        if sub.is_dir():
            for stale in sub.glob(f".*{PARTIAL}.*"):
                stale.unlink(missing_ok=True)
                removed += 1
    return removed


def write_text(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json(path: Path, data, indent: int = 2) -> None:
    write_text(path, json.dumps(data, indent=indent, default=str) + "\n")


def write_csv(path: Path, header, rows) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def write_records(path: Path, rows, float_format: str = ".6g") -> None:
    """Rows of dicts as CSV: a column per key in the order first seen, floats in ``float_format``,
    a missing value or None empty."""
    header = list(dict.fromkeys(key for row in rows for key in row))
    write_csv(path, header, [[format(v, float_format) if isinstance(v, float) else v
                              for v in (row.get(key) for key in header)] for row in rows])


def write_npz(path: Path, compressed: bool = False, **arrays) -> None:
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        (np.savez_compressed if compressed else np.savez)(f, **arrays)


def save_figure(fig, path: Path, dpi: int = 110) -> None:
    """A matplotlib figure as PNG; the figure is closed."""
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)


def save_image(array: np.ndarray, path: Path) -> None:
    """An RGB array (rows top-down) as PNG."""
    from PIL import Image

    with atomic_path(path) as tmp:
        Image.fromarray(array).save(tmp, format="png")
