"""The tables of a unit's methods (`spanfx normtable`, `spanfx persptable`) as one output set:
NAME.csv (every row, floats to 6 significant digits), NAME.md (a readable extract) and NAME.png
(a plot), written atomically (outset.py), the old set kept whole until the new one replaces it."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Callable

from .stream import atomic_write


def files(name: str) -> tuple[str, str, str]:
    return f"{name}.csv", f"{name}.md", f"{name}.png"


def write(out: Path, name: str, columns: list[str], rows: list[dict], markdown: Callable[[list[dict]], str],
          figure: Callable[[list[dict]], object], dpi: int = 100) -> list[dict]:
    """Writes the set; `figure` draws the rows into a matplotlib figure (closed here)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .outset import OutputSet

    csv_name, md_name, png_name = files(name)
    text = io.StringIO()
    w = csv.DictWriter(text, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    fig = figure(rows)
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=dpi)
    plt.close(fig)
    with OutputSet(out, name, files(name)) as o:
        atomic_write(o.path / csv_name, lambda f: f.write(text.getvalue().encode()))
        atomic_write(o.path / md_name, lambda f: f.write(markdown(rows).encode()))
        atomic_write(o.path / png_name, lambda f: f.write(png.getvalue()))
        o.commit()
    return rows
