"""Annotated side-by-side frames and their MP4 / GIF files (for `python -m mjx_maml.render`).

- `annotate`: text lines drawn on a frame (Pillow's default font, on a dark band for legibility).
- `side_by_side`: panels of equal size in one row, a gap between them.
- `write_gif`: Pillow, always available (a dependency of matplotlib and brax).
- `write_mp4`: H.264 through imageio's PyAV plugin; both come with the `render` extra
  (`pip install 'mjx_maml[render]'`): `mp4_missing()` names what is not installed.

Files are written atomically (`mjx_maml.outputs.atomic_path`). Plain Python at import (NumPy, Pillow,
imageio are imported when used), so the command's --help stays fast.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from mjx_maml.outputs import atomic_path

if TYPE_CHECKING:
    import numpy as np

GAP = 4  # pixels between panels
MP4_PACKAGES = {"imageio": "imageio", "av": "av"}  # module -> PyPI package
MP4_INSTALL = "pip install 'mjx_maml[render]' (or: pip install imageio av)"
MAX_GIF_FPS = 50  # GIF delays are whole centiseconds, and viewers slow down delays under 2 cs


def mp4_missing() -> list[str]:
    """The PyPI packages MP4 writing needs that are not installed (empty: MP4 works)."""
    return [package for module, package in MP4_PACKAGES.items() if importlib.util.find_spec(module) is None]


def annotate(frame: np.ndarray, lines: Sequence[str]) -> np.ndarray:
    """`frame` (H, W, 3) uint8 with `lines` drawn at its top left on a dark band; a new array."""
    import numpy as np
    from PIL import Image, ImageDraw, ImageFont

    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image, "RGBA")
    font = ImageFont.load_default()
    text = "\n".join(lines)
    *_, right, bottom = draw.multiline_textbbox((4, 3), text, font=font)
    draw.rectangle((0, 0, right + 4, bottom + 3), fill=(0, 0, 0, 150))
    draw.multiline_text((4, 3), text, font=font, fill=(255, 255, 255, 255))
    return np.asarray(image)


def side_by_side(panels: Sequence[np.ndarray]) -> np.ndarray:
    """Panels (H, W, 3) uint8 in one row, GAP black pixels apart: (H, n * W + (n - 1) * GAP, 3)."""
    import numpy as np

    height = panels[0].shape[0]
    gap = np.zeros((height, GAP, 3), np.uint8)
    row = [panels[0]]
    for panel in panels[1:]:
        row += [gap, panel]
    return np.concatenate(row, axis=1)


def write_gif(path: Path, frames: np.ndarray, fps: int) -> None:
    """frames (T, H, W, 3) uint8 as a looping GIF at `fps` frames per second (1..MAX_GIF_FPS)."""
    from PIL import Image

    if not 1 <= fps <= MAX_GIF_FPS:
        raise ValueError(f"a GIF's fps must be in [1, {MAX_GIF_FPS}]; got {fps}")
    images = [Image.fromarray(f) for f in frames]
    with atomic_path(path) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=1000 / fps, loop=0)


def write_mp4(path: Path, frames: np.ndarray, fps: int) -> None:
    """frames (T, H, W, 3) uint8 as an H.264 MP4 (yuv420p) at `fps` frames per second.

    Odd sizes are padded by one black row / column (yuv420p needs even ones).

    Raises:
      ValueError: if imageio or PyAV is missing, naming what to install.
    """
    missing = mp4_missing()
    if missing:
        raise ValueError(f"writing MP4 needs {' and '.join(missing)}, not installed: {MP4_INSTALL}")
    import imageio.v3 as iio
    import numpy as np

    _, height, width, _ = frames.shape
    frames = np.pad(frames, ((0, 0), (0, height % 2), (0, width % 2), (0, 0)))
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, frames, plugin="pyav", codec="libx264", fps=fps, out_pixel_format="yuv420p")
