"""Texture tiles: grey photographs shipped in scikit-image, image files, or seeded patterns.

Every texture is a square ``TILE_PX × TILE_PX`` uint8 tile that repeats seamlessly in the
renderer (procedural patterns are exactly periodic; photographs are centre crops, not periodic,
so their seams show as straight edges, harmless for feature detection). Tiles are built once per
process and cached in memory (read-only arrays).

scikit-image ships some photographs inside its wheel (brick, gravel, grass, camera, coffee,
astronaut, ...); they are read straight from the installed package folder, never downloaded.
"""

from __future__ import annotations

import functools
from importlib import resources
from pathlib import Path

import cv2
import numpy as np

from sotnav.world.errors import TextureError
from sotnav.world.model import TILE_PX, TextureSpec

#: Procedural pattern names accepted by :func:`procedural_tile`.
PROCEDURAL_PATTERNS: tuple[str, ...] = ("value_noise", "checker", "blobs")


def _skimage_folder() -> Path:
    try:
        return Path(str(resources.files("skimage") / "data"))
    except ModuleNotFoundError as error:
        raise TextureError(
            "textures with source 'skimage' need scikit-image (pip install scikit-image); "
            "or use source 'procedural'"
        ) from error


def shipped_skimage_images() -> tuple[str, ...]:
    """File names of the images shipped inside the installed scikit-image wheel."""
    folder = _skimage_folder()
    return tuple(sorted(p.name for p in folder.iterdir() if p.suffix in (".png", ".jpg")))


def _read_grey(path: Path, what: str) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise TextureError(f"{what}: cannot read image file {path}")
    return image


def _square_tile(image: np.ndarray) -> np.ndarray:
    """Centre-crop to a square and resize to ``TILE_PX × TILE_PX`` (area filter when shrinking)."""
    h, w = image.shape
    side = min(h, w)
    y0, x0 = (h - side) // 2, (w - side) // 2
    crop = image[y0 : y0 + side, x0 : x0 + side]
    interp = cv2.INTER_AREA if side > TILE_PX else cv2.INTER_CUBIC
    return cv2.resize(crop, (TILE_PX, TILE_PX), interpolation=interp)


def _stretch(values: np.ndarray) -> np.ndarray:
    """Map the 1st..99th percentile range of ``values`` to 0..255 as uint8."""
    lo, hi = np.percentile(values, [1.0, 99.0])
    scaled = (values - lo) * (255.0 / max(float(hi - lo), 1e-9))
    return np.clip(scaled, 0.0, 255.0).astype(np.uint8)


def _periodic_noise(rng: np.random.Generator, wavelength_px: float) -> np.ndarray:
    """Exactly periodic multi-octave noise: white noise shaped by a 1/f spectrum up to 1/λ."""
    white = rng.standard_normal((TILE_PX, TILE_PX))
    freq = np.fft.fftfreq(TILE_PX)
    radius = np.hypot(freq[:, None], freq[None, :])
    f_min = 1.0 / max(wavelength_px, 2.0)
    gain = 1.0 / np.maximum(radius, f_min)
    gain[radius > 0.25] = 0.0  # keep above 4 texture pixels per period (no texel-level noise)
    gain[0, 0] = 0.0
    return np.real(np.fft.ifft2(np.fft.fft2(white) * gain))


def procedural_tile(pattern: str, seed: int, feature_px: float) -> np.ndarray:
    """A seeded periodic procedural tile (TILE_PX, TILE_PX) uint8.

    Args:
        pattern: ``"value_noise"`` (multi-octave 1/f noise), ``"checker"`` (squares of side
            ``feature_px``, exact and high-contrast: good for sub-pixel tests), or ``"blobs"``
            (thresholded noise: sharp-edged random blobs, rich in corners).
        seed: Random seed (ignored by ``checker``).
        feature_px: Coarsest wavelength (noise, blobs) or square side (checker) [texture pixels].

    Returns:
        The tile.

    Raises:
        TextureError: If the pattern is unknown or ``feature_px`` does not fit the tile.
    """
    if pattern not in PROCEDURAL_PATTERNS:
        raise TextureError(
            f"unknown procedural pattern {pattern!r}; valid patterns: {list(PROCEDURAL_PATTERNS)}"
        )
    if not 2.0 <= feature_px <= TILE_PX:
        raise TextureError(f"feature_px={feature_px} must be in [2, {TILE_PX}] texture pixels")
    rng = np.random.default_rng(seed)
    if pattern == "checker":
        side = round(feature_px)
        if TILE_PX % (2 * side) != 0:
            raise TextureError(
                f"checker feature_px={feature_px} must divide {TILE_PX // 2} so the tile repeats"
            )
        index = np.arange(TILE_PX) // side
        board = (index[:, None] + index[None, :]) % 2
        return np.where(board == 1, 230, 25).astype(np.uint8)
    noise = _periodic_noise(rng, feature_px)
    if pattern == "value_noise":
        return _stretch(noise)
    fine = _periodic_noise(rng, feature_px / 4.0)
    levels = np.digitize(noise, np.percentile(noise, [33.0, 66.0]))
    base = np.array([40.0, 130.0, 215.0])[levels]
    return np.clip(base + 12.0 * fine / (np.std(fine) + 1e-12), 0.0, 255.0).astype(np.uint8)


@functools.lru_cache(maxsize=64)
def _tile_cached(
    source: str, identifier: str, seed: int, feature_px: float, eq: bool
) -> np.ndarray:
    what = f"texture ({source}: {identifier})"
    if source == "skimage":
        folder = _skimage_folder()
        path = folder / identifier
        if not path.is_file():
            raise TextureError(
                f"{what}: {identifier!r} is not shipped in the scikit-image wheel (it may be a "
                f"downloadable image); shipped images: {list(shipped_skimage_images())}"
            )
        tile = _square_tile(_read_grey(path, what))
    elif source == "file":
        tile = _square_tile(_read_grey(Path(identifier), what))
    elif source == "procedural":
        tile = procedural_tile(identifier, seed, feature_px)
    else:
        raise TextureError(f"{what}: unknown source; valid: ['skimage', 'procedural', 'file']")
    if eq:
        tile = cv2.equalizeHist(tile)
    tile = np.ascontiguousarray(tile)
    tile.setflags(write=False)
    return tile


def texture_tile(spec: TextureSpec) -> np.ndarray:
    """The (TILE_PX, TILE_PX) uint8 read-only tile of ``spec``, built once and cached.

    Raises:
        TextureError: If the source or pattern is unknown or the image cannot be read.
    """
    return _tile_cached(spec.source, spec.identifier, spec.seed, spec.feature_px, spec.equalize)
