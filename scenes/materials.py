"""Procedural surface textures (numpy, from the scene seed) for the MJCF export.

Each textured material is a seamless (periodic) ``TEXTURE_PX`` x ``TEXTURE_PX`` RGB
image covering **one metre by one metre** of surface (MuJoCo ``texrepeat`` 1 per metre
with ``texuniform``), i.e. about 2 mm per texel. The pattern is band-limited pink noise
(periods from 1 cm to 50 cm) plus a stronger fine band (periods of 2-8 texels, i.e.
4-16 mm, which block matching at 640x480 needs from 1 m to 6 m) blended with the material's structure (brick courses, tile
grout, wood grain), mapped around a bright mean grey level (about 120-170) with a
standard deviation of about 26-32 grey levels (``contrast`` scales it), as NOTES.md "Stereo on rendered
images" asks. ``plain`` has no texture: a uniform colour, the hard case for stereo
(§4.4, §8.3.2). ``dark`` is textured like the others but dim and of low contrast (mean
grey about 45, std about 9): dark asphalt or rubber matting, a hard case for block
matching under image noise. ``glass`` is transparent: it has no texture and is not
rendered at all (see :mod:`scenes.mjcf`); the ground truth treats it as solid.
"""

from __future__ import annotations

import functools
import io

import numpy as np

TEXTURE_PX = 512
TEXTURE_METRES = 1.0  # one texture repeat per metre

#: mean RGB (0..255) and noise contrast (grey levels, std) per material
PALETTE: dict[str, tuple[tuple[float, float, float], float]] = {
    "concrete": ((150.0, 148.0, 142.0), 38.0),
    "asphalt": ((118.0, 118.0, 122.0), 40.0),
    "wood": ((165.0, 120.0, 80.0), 36.0),
    "brick": ((170.0, 90.0, 70.0), 34.0),
    "tile": ((175.0, 172.0, 165.0), 34.0),
    "grass": ((95.0, 150.0, 70.0), 40.0),
    "dark": ((46.0, 45.0, 44.0), 12.0),
}
PLAIN_RGB = (0.72, 0.72, 0.70)
#: Colour of glass in mesh exports (RGBA 0..1); MuJoCo never draws it.
GLASS_RGBA = (0.75, 0.88, 0.95, 0.3)

#: Materials cameras cannot see: solid for the ground truth, the robot and planning,
#: absent from rendered images and depth (and skipped by ``scenes.raycast`` unless asked).
TRANSPARENT = ("glass",)

TEXTURED = tuple(PALETTE)


def _pink(rng: np.random.Generator, n: int, lo_px: float, hi_px: float, aniso=(1.0, 1.0)):
    """Periodic noise with a flat-per-octave spectrum between periods ``lo_px`` and
    ``hi_px`` (pixels); zero mean, unit std."""
    white = rng.standard_normal((n, n))
    f = np.fft.fftfreq(n)
    fy, fx = np.meshgrid(f * aniso[1], f * aniso[0], indexing="ij")
    fr = np.hypot(fx, fy)
    band = (fr >= 1.0 / hi_px) & (fr <= 1.0 / lo_px)
    amp = np.where(band, 1.0 / np.maximum(fr, 1e-9), 0.0)
    out = np.real(np.fft.ifft2(np.fft.fft2(white) * amp))
    out -= out.mean()
    return out / (out.std() + 1e-12)


def texture_image(material: str, seed: int = 0, size: int = TEXTURE_PX) -> np.ndarray:
    """RGB texture (``(size, size, 3)`` uint8) of ``material`` covering one metre square.

    Parameters
    ----------
    material : str
        One of :data:`TEXTURED`.
    seed : int
        Scene seed; each material mixes in its own index so materials differ.
    """
    if material not in PALETTE:
        raise ValueError(f"material {material!r} has no texture")
    rng = np.random.default_rng([int(seed), TEXTURED.index(material)])
    px_per_m = size / TEXTURE_METRES
    lo, hi = max(2.0, 0.006 * px_per_m), 0.5 * px_per_m
    g = _pink(rng, size, lo, hi)
    fine = _pink(rng, size, 2.0, 8.0)
    g = 0.5 * g + 1.0 * fine
    yy, xx = np.mgrid[0:size, 0:size] / px_per_m  # metres
    if material == "brick":
        course = 0.25  # 4 courses per metre; bricks 0.5 m long
        row = np.floor(yy / course)
        xb = (xx + 0.25 * (row % 2)) % 0.5
        mortar = (np.minimum(yy % course, course - yy % course) < 0.012) | (
            np.minimum(xb, 0.5 - xb) < 0.012)
        g = np.where(mortar, g * 0.5 + 1.6, g + 0.4 * rng.standard_normal(int(row.max()) + 1)[
            row.astype(int)])
    elif material == "tile":
        t = 0.25  # 0.25 m tiles
        grout = (np.minimum(xx % t, t - xx % t) < 0.008) | (np.minimum(yy % t, t - yy % t) < 0.008)
        g = np.where(grout, -2.0, g)
    elif material == "wood":
        grain = _pink(rng, size, 3.0, 60.0, aniso=(0.08, 1.0))
        g = 0.6 * g + 0.9 * grain
    elif material == "grass":
        g = 0.5 * g + 1.0 * _pink(rng, size, 2.0, 4.0)
    mean, contrast = PALETTE[material]
    g = g / (g.std() + 1e-12)
    tint = np.array(mean)[None, None, :] / 255.0
    val = np.clip(np.array(mean)[None, None, :] + contrast * g[..., None] * (0.6 + 0.4 * tint),
                  0, 255)
    return val.astype(np.uint8)


@functools.lru_cache(maxsize=64)
def texture_png(material: str, seed: int = 0, size: int = TEXTURE_PX) -> bytes:
    """PNG bytes of :func:`texture_image` (cached per material, seed and size). Fast
    compression (level 1): the pixels are the same, the encoding 4x quicker."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(texture_image(material, seed, size)).save(buf, format="PNG",
                                                              compress_level=1)
    return buf.getvalue()
