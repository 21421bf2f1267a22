"""What every paper's figures share: a matplotlib (Agg) figure of stacked panels,
written atomically as a PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_synergy import replay


def new_figure(rows: int):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(rows, 1, figsize=(7, 2.2 * rows), sharex=True)
    return plt, figure, np.atleast_1d(axes)


def save_figure(
    plt, figure, path: Path, metadata: dict | None = None, rect=None
) -> Path:
    """Writes ``figure`` as a PNG atomically; ``metadata`` (e.g. Title,
    Description) goes into the PNG's text chunks; ``rect`` (left, bottom,
    right, top in figure fractions) is where the axes go, leaving the rest
    for text placed on the figure."""
    import io

    figure.tight_layout(rect=rect)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110, metadata=metadata)
    plt.close(figure)
    return replay.write_atomically(path, buffer.getvalue())
