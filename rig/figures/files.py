"""A matplotlib figure written as a PNG file, the one way `hwm plot` and `hwm paper` do it.

Through the shared output opener (``rig.output_files``): never onto a file the command reads or
onto any recording, written under a temporary name and renamed once whole. The PNG is
compressed at zlib's level 1: the figures of a long recording are drawn in about half the time
of the default level 6, for files about a third larger (a few hundred kB each).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from rig.output_files import PathLike, output_path

if TYPE_CHECKING:
    from matplotlib.figure import Figure

PNG_COMPRESS_LEVEL = 1


def write_png(
    figure: Figure,
    path: Path,
    *,
    reads: Iterable[PathLike] = (),
    force: bool = True,
    dpi: float | None = None,
) -> Path:
    """Draw ``figure`` into ``path`` (replacing a figure there unless ``force`` is False);
    raises ``rig.output_files.OutputFileError`` for an output it must not or cannot write."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(figure)  # a figure made without pyplot has no canvas of its own yet
    with output_path(path, reads=reads, force=force, force_option=None) as part:
        figure.savefig(
            part,
            format="png",
            dpi=dpi if dpi is not None else "figure",
            pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL},
        )
    return path
