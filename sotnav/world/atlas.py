"""Mip-mapped texture atlas: every texture tile and every uniform intensity, with wrap borders.

Layout (uint8, one channel): one column of width ``TILE_PX + 2`` per entry (texture or uniform
intensity), and in each column the mip levels stacked from the top: level ``l`` is the tile shrunk
to ``TILE_PX / 2**l`` pixels, surrounded by a one-pixel border copied from the opposite side, so
that bilinear sampling of a repeating tile is seamless. Column ``c`` starts at x = ``c·(TILE_PX+2)``
and level ``l`` at y = ``level_rows[l]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sotnav.world.errors import TextureError
from sotnav.world.model import TILE_PX, World
from sotnav.world.textures import texture_tile

#: cv2.remap stores coordinates as 16-bit integers internally: the atlas must stay below this.
_MAX_ATLAS_SIDE = 32000


@dataclass(frozen=True)
class TextureAtlas:
    """The atlas image and where each texture and uniform intensity lives in it.

    Attributes:
        image: Atlas (rows, columns) uint8.
        columns: Column index of each entry, keyed by texture name or ``"#<intensity>"``.
        level_rows: Top row (L + 1,) of each mip level's padded tile [px], float32.
        num_levels: Number of mip levels L + 1 (level 0 is the full-resolution tile).
        column_width: Width of one column [px] (``TILE_PX + 2``).
    """

    image: np.ndarray
    columns: dict[str, int]
    level_rows: np.ndarray
    num_levels: int
    column_width: int

    def column(self, key: str) -> int:
        """Column of a texture name or ``"#<intensity>"`` key; raises listing the valid keys."""
        if key not in self.columns:
            raise TextureError(f"atlas has no entry {key!r}; entries: {sorted(self.columns)}")
        return self.columns[key]


def _mip_chain(tile: np.ndarray, num_levels: int) -> list[np.ndarray]:
    chain = [tile]
    for _ in range(1, num_levels):
        prev = chain[-1]
        half = prev.shape[0] // 2
        # Exact 2x2 box average (tiles are powers of two): keeps every level periodic.
        blocks = prev.reshape(half, 2, half, 2).astype(np.uint16).sum(axis=(1, 3))
        chain.append(((blocks + 2) // 4).astype(np.uint8))
    return chain


def atlas_key(texture: str | None, intensity: int | None) -> str:
    """Atlas key of an appearance: the texture name, or ``"#<intensity>"`` when uniform."""
    return texture if texture is not None else f"#{intensity}"


def build_atlas(world: World, background_intensity: int, num_levels: int = 6) -> TextureAtlas:
    """Build the atlas of every appearance used by ``world`` plus the background intensity.

    Args:
        world: The world whose rectangles' appearances are needed.
        background_intensity: Grey level of pixels where no surface is seen [0..255].
        num_levels: Mip levels, 1 ≤ num_levels ≤ log2(TILE_PX) − 1.

    Raises:
        TextureError: If a texture cannot be built or the atlas would be too wide for cv2.remap.
    """
    max_levels = int(np.log2(TILE_PX)) - 1
    if not 1 <= num_levels <= max_levels:
        raise TextureError(f"num_levels={num_levels} must be in [1, {max_levels}]")
    if not 0 <= background_intensity <= 255:
        raise TextureError(f"background_intensity={background_intensity} is outside 0..255")
    keys: list[str] = []
    tiles: dict[str, np.ndarray] = {}
    for rect in world.rectangles:
        app = rect.appearance
        key = atlas_key(app.texture, app.intensity)
        if key in tiles:
            continue
        if app.texture is not None:
            if app.texture not in world.textures:
                raise TextureError(
                    f"rectangle {rect.name!r} uses texture {app.texture!r}, not defined; "
                    f"defined textures: {sorted(world.textures)}"
                )
            tiles[key] = texture_tile(world.textures[app.texture])
        else:
            tiles[key] = np.full((TILE_PX, TILE_PX), app.intensity, dtype=np.uint8)
        keys.append(key)
    background_key = f"#{background_intensity}"
    if background_key not in tiles:
        tiles[background_key] = np.full((TILE_PX, TILE_PX), background_intensity, dtype=np.uint8)
        keys.append(background_key)

    column_width = TILE_PX + 2
    sizes = [TILE_PX >> level for level in range(num_levels)]
    level_rows = np.cumsum([0] + [s + 2 for s in sizes[:-1]]).astype(np.float32)
    height = int(level_rows[-1]) + sizes[-1] + 2
    width = column_width * len(keys)
    if width > _MAX_ATLAS_SIDE:
        raise TextureError(
            f"{len(keys)} distinct appearances make the atlas {width} px wide, over "
            f"{_MAX_ATLAS_SIDE} px; use at most {_MAX_ATLAS_SIDE // column_width} appearances"
        )
    image = np.zeros((height, width), dtype=np.uint8)
    for col, key in enumerate(keys):
        for level, mip in enumerate(_mip_chain(tiles[key], num_levels)):
            padded = cv2.copyMakeBorder(mip, 1, 1, 1, 1, cv2.BORDER_WRAP)
            y0, x0 = int(level_rows[level]), col * column_width
            image[y0 : y0 + padded.shape[0], x0 : x0 + padded.shape[1]] = padded
    image.setflags(write=False)
    return TextureAtlas(
        image=image,
        columns={key: i for i, key in enumerate(keys)},
        level_rows=level_rows,
        num_levels=num_levels,
        column_width=column_width,
    )
