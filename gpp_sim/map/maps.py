"""Occupancy maps in the ROS map_server format (YAML + PGM/PNG) and MovingAI ``.map``.

Loading follows map_server's image loader: pixel value = mean of the colour
channels (255 - value with ``negate``); ``raw`` mode keeps it; otherwise
p = (255 - value) / 255 is occupied (100) above ``occupied_thresh``, free (0)
below ``free_thresh``, and in between unknown (-1) in ``trinary`` mode (or where
a pixel's alpha is not opaque) and 1 + 98 (p - free) / (occupied - free) in
``scale`` mode. Image row 0 is the top of the map; ``data`` row 0 is the bottom.
"""

from __future__ import annotations

import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import MapError
from .grid import GridFrame

FREE = 0
OCCUPIED = 100
UNKNOWN = -1
MODES = ("trinary", "scale", "raw")
MOVINGAI_PASSABLE = frozenset(".GS")
MOVINGAI_BLOCKED = frozenset("@OTW")


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """An occupancy grid: int8 ``data`` [row, col], row 0 at the bottom (lowest y).

    Values: -1 unknown, 0 free, 100 occupied, 1..99 in scale mode.
    """

    data: np.ndarray = field(repr=False)
    frame: GridFrame
    source: str | None = None
    mode: str = "trinary"
    occupied_thresh: float = 0.65
    free_thresh: float = 0.196

    @property
    def width(self) -> int:
        return self.frame.width

    @property
    def height(self) -> int:
        return self.frame.height

    @property
    def resolution(self) -> float:
        return self.frame.resolution

    @property
    def origin(self) -> tuple[float, float, float]:
        return (self.frame.origin_x, self.frame.origin_y, 0.0)

    def occupied_mask(self) -> np.ndarray:
        """100, and in raw mode every byte 101..254 (read unsigned, as costmap_2d does)."""
        u = self.data.view(np.uint8)
        return (u >= OCCUPIED) & (u != 255)

    def occupied_at(self, row: int, col: int) -> bool:
        """Whether one cell is occupied (the rule of ``occupied_mask``)."""
        u = int(self.data[row, col]) & 0xFF
        return u >= OCCUPIED and u != 255

    def free_mask(self) -> np.ndarray:
        return self.data == FREE

    def unknown_mask(self) -> np.ndarray:
        return self.data == UNKNOWN

    def fractions(self) -> dict[str, float]:
        """Fractions of free, occupied and unknown cells (scale values 1..99 count as neither)."""
        n = self.data.size
        return {
            "free": float(np.count_nonzero(self.free_mask()) / n),
            "occupied": float(np.count_nonzero(self.occupied_mask()) / n),
            "unknown": float(np.count_nonzero(self.unknown_mask()) / n),
        }

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        return self.frame.world_to_cell(x, y)

    def cell_to_world(self, row, col):
        return self.frame.cell_to_world(row, col)

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, path: str | os.PathLike, *, resolution: float | None = None) -> "OccupancyMap":
        """Load a ROS map YAML (``.yaml``/``.yml``) or a MovingAI ``.map`` file."""
        p = Path(path)
        if not p.is_file():
            raise MapError(f"{p}: map file not found (give a ROS map .yaml or a MovingAI .map)")
        if p.suffix.lower() == ".map":
            return load_movingai(p, resolution=1.0 if resolution is None else resolution)
        return load_ros_yaml(p)

    @classmethod
    def from_array(cls, data, *, resolution: float, origin=(0.0, 0.0), source: str | None = None) -> "OccupancyMap":
        arr = np.ascontiguousarray(data, dtype=np.int8)
        if arr.ndim != 2 or arr.size == 0:
            raise MapError(f"{source or 'map'}: occupancy data must be a non-empty 2-D array")
        _check_resolution(resolution, source or "map")
        frame = GridFrame(arr.shape[1], arr.shape[0], float(resolution), float(origin[0]), float(origin[1]))
        return cls(arr, frame, source)

    # ------------------------------------------------------------------ saving
    def save(self, yaml_path: str | os.PathLike, *, image_name: str | None = None) -> Path:
        """Write YAML + binary PGM that map_server loads back to exactly this grid.

        Trinary grids are written as map_saver does (254 free, 0 occupied,
        205 unknown, free_thresh 0.196); grids with scale values use ``raw`` mode.
        """
        yaml_path = Path(yaml_path)
        image_name = image_name or yaml_path.with_suffix(".pgm").name
        d = self.data
        trinary = bool(np.isin(d, (FREE, OCCUPIED, UNKNOWN)).all())
        if trinary:
            img = np.full(d.shape, 205, dtype=np.uint8)
            img[d == FREE] = 254
            img[d == OCCUPIED] = 0
            mode, occ_t, free_t = "trinary", 0.65, 0.196
        else:
            img = d.view(np.uint8).copy()  # raw: -1 is stored as 255
            mode, occ_t, free_t = "raw", 0.65, 0.196
        try:
            yaml_path.parent.mkdir(parents=True, exist_ok=True)
            write_pgm(yaml_path.parent / image_name, img[::-1])
            doc = {
                "image": image_name,
                "mode": mode,
                "resolution": float(self.resolution),
                "origin": [float(self.frame.origin_x), float(self.frame.origin_y), 0.0],
                "negate": 0,
                "occupied_thresh": occ_t,
                "free_thresh": free_t,
            }
            yaml_path.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
        except OSError as exc:
            raise MapError(f"{yaml_path}: cannot write map ({exc.strerror or exc})") from None
        return yaml_path


# ---------------------------------------------------------------------- ROS YAML
def _check_resolution(res: Any, where: str) -> float:
    if isinstance(res, bool) or not isinstance(res, (int, float)) or not math.isfinite(res) or res <= 0:
        raise MapError(f"{where}: field 'resolution' must be a number > 0 (metres per cell), got {res!r}")
    return float(res)


def _number(doc: dict, key: str, where: str, default=None) -> float:
    if key not in doc:
        if default is None:
            raise MapError(f"{where}: missing required field '{key}'")
        return default
    v = doc[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise MapError(f"{where}: field '{key}' must be a finite number, got {v!r}")
    return float(v)


def load_ros_yaml(path: Path) -> OccupancyMap:
    where = str(path)
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError, ValueError) as exc:
        raise MapError(f"{where}: not a valid YAML map file ({type(exc).__name__})") from None
    except OSError as exc:
        raise MapError(f"{where}: cannot read ({exc.strerror or exc})") from None
    if not isinstance(doc, dict):
        raise MapError(f"{where}: a map YAML must be a mapping with keys image, resolution, origin, ...")
    image = doc.get("image")
    if not isinstance(image, str) or not image.strip():
        raise MapError(f"{where}: missing or invalid field 'image' (path of the PGM/PNG, relative to the YAML)")
    resolution = _check_resolution(doc.get("resolution"), where) if "resolution" in doc else None
    if resolution is None:
        raise MapError(f"{where}: missing required field 'resolution'")
    origin = doc.get("origin")
    if (not isinstance(origin, (list, tuple)) or len(origin) != 3
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in origin)):
        raise MapError(f"{where}: field 'origin' must be [x, y, yaw] with finite numbers, got {origin!r}")
    if abs(float(origin[2])) > 1e-9:
        raise MapError(f"{where}: field 'origin' has yaw {origin[2]!r}; rotated maps are not supported "
                       "(rotate the image and set yaw to 0)")
    mode = doc.get("mode", "trinary")
    if mode not in MODES:
        raise MapError(f"{where}: field 'mode' must be one of {', '.join(MODES)}, got {mode!r}")
    occ_t = _number(doc, "occupied_thresh", where, 0.65)
    free_t = _number(doc, "free_thresh", where, 0.196)
    if not (0.0 <= free_t <= 1.0 and 0.0 <= occ_t <= 1.0):
        raise MapError(f"{where}: thresholds must lie in [0, 1], got free_thresh {free_t}, occupied_thresh {occ_t}")
    if free_t >= occ_t:
        raise MapError(f"{where}: free_thresh ({free_t}) must be smaller than occupied_thresh ({occ_t})")
    negate = doc.get("negate", 0)
    if negate not in (0, 1, True, False):
        raise MapError(f"{where}: field 'negate' must be 0 or 1, got {negate!r}")
    img_path = Path(image) if os.path.isabs(image) else path.parent / image
    pixels, alpha = read_image(img_path)
    data = interpret_pixels(pixels, alpha, mode=mode, negate=bool(negate),
                            occupied_thresh=occ_t, free_thresh=free_t)
    frame = GridFrame(data.shape[1], data.shape[0], resolution, float(origin[0]), float(origin[1]))
    return OccupancyMap(data, frame, str(path), mode, occ_t, free_t)


def interpret_pixels(pixels: np.ndarray, alpha: np.ndarray | None, *, mode: str, negate: bool,
                     occupied_thresh: float, free_thresh: float) -> np.ndarray:
    """map_server's rule for a (rows top-down) grey image -> int8 grid (rows bottom-up)."""
    value = pixels.astype(np.float64)
    if negate:
        value = 255.0 - value
    if mode == "raw":
        out = np.rint(value).astype(np.int64).astype(np.uint8).view(np.int8)
        return np.ascontiguousarray(out[::-1])
    p = (255.0 - value) / 255.0
    out = np.full(p.shape, UNKNOWN, dtype=np.int8)
    occupied = p > occupied_thresh
    free = p < free_thresh
    if mode == "scale":
        mid = ~occupied & ~free
        if alpha is not None:
            mid &= alpha >= 255
        ratio = (p - free_thresh) / (occupied_thresh - free_thresh)
        out[mid] = (1 + np.rint(98.0 * ratio[mid])).astype(np.int8)
    out[occupied] = OCCUPIED
    out[free] = FREE
    return np.ascontiguousarray(out[::-1])


# ---------------------------------------------------------------------- images
def read_image(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Read a PGM (P2/P5) or any image imageio decodes; return (grey 0..255 float, alpha or None)."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise MapError(f"{path}: image file not found (the 'image' field is relative to the YAML)") from None
    except OSError as exc:
        raise MapError(f"{path}: cannot read image ({exc.strerror or exc})") from None
    if raw[:2] in (b"P2", b"P5"):
        return parse_pgm(raw, str(path)), None
    try:
        import imageio.v3 as iio

        arr = np.asarray(iio.imread(io.BytesIO(raw), plugin="pillow"))
    except Exception as exc:  # imageio raises many types for corrupt data
        raise MapError(f"{path}: not a readable PGM/PNG image ({type(exc).__name__}); "
                       "give an 8-bit greyscale PGM or PNG") from None
    if arr.ndim == 2:
        grey, alpha = arr, None
    elif arr.ndim == 3 and arr.shape[2] in (1, 2, 3, 4):
        ch = arr.shape[2]
        has_alpha = ch in (2, 4)
        colour = arr[..., : ch - 1] if has_alpha else arr
        grey = colour.astype(np.float64).mean(axis=2)
        alpha = arr[..., -1].astype(np.float64) if has_alpha else None
    else:
        raise MapError(f"{path}: unsupported image shape {arr.shape}; give a greyscale or RGB(A) image")
    if arr.dtype == np.uint16:
        grey = grey / 257.0
        alpha = None if alpha is None else alpha / 257.0
    elif arr.dtype != np.uint8:
        raise MapError(f"{path}: unsupported pixel type {arr.dtype}; give an 8-bit image")
    if grey.size == 0:
        raise MapError(f"{path}: image is empty")
    return np.asarray(grey, dtype=np.float64), alpha


_PGM_SPACE = b" \t\n\v\f\r"


def _plain_p5(raw: bytes) -> tuple[int, int, int] | None:
    """(width, height, offset of the pixels) of a binary PGM with maxval 255 whose pixel
    bytes are exactly width x height after the header; None for anything else.

    The header is read as Pillow reads it: "P5" and a whitespace byte, then three tokens
    that each end at a whitespace byte, where a ``#`` skips to the next CR or LF and the
    token goes on after it; the pixels follow the byte that ended the third token."""
    n = len(raw)
    if n < 3 or raw[:2] != b"P5" or raw[2] not in _PGM_SPACE:
        return None
    pos = 3
    values = []
    while len(values) < 3:
        token = bytearray()
        while True:
            if pos >= n or len(token) > 10:
                return None
            c = raw[pos]
            pos += 1
            if c in _PGM_SPACE:
                if token:
                    break
            elif c == 0x23:                       # '#': the rest of the line is a comment
                while pos < n and raw[pos] not in b"\r\n":
                    pos += 1
                pos += 1
            elif 0x30 <= c <= 0x39:
                token.append(c)
            else:
                return None                       # signs, letters ...: let Pillow judge
        values.append(int(token))
    width, height, maxval = values
    if maxval != 255 or width < 1 or height < 1:
        return None
    return (width, height, pos) if n - pos == width * height else None


def parse_pgm(raw: bytes, where: str) -> np.ndarray:
    """Decode a binary (P5) or ASCII (P2) PGM; any maxval up to 65535, scaled to 0..255.

    The common map file, 8-bit P5 with maxval 255 and nothing after the pixels, is read
    straight into numpy (what Pillow gives for it, without Pillow's import); any other
    goes through Pillow, which scales 8-bit data to 0..255 and 16-bit data to 0..65535;
    the latter is brought to 0..255 (rounded) as map_server's SDL_image reading does for 8 bits.
    """
    plain = _plain_p5(raw)
    if plain is not None:
        width, height, offset = plain
        return np.frombuffer(raw, np.uint8, width * height, offset).reshape(height, width).astype(np.float64)
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(io.BytesIO(raw)) as img:
            img.load()
            arr = np.asarray(img)
    except (OSError, ValueError, SyntaxError, UnidentifiedImageError) as exc:
        raise MapError(f"{where}: not a readable PGM ({str(exc) or type(exc).__name__}); "
                       "give an 8- or 16-bit greyscale PGM (P5 or P2)") from None
    if arr.ndim != 2:
        raise MapError(f"{where}: a PGM map must be greyscale, got an image of shape {arr.shape}")
    if arr.dtype == np.uint8:
        return arr.astype(np.float64)
    return np.rint(arr.astype(np.float64) / 257.0)


def write_pgm(path: Path, img: np.ndarray) -> None:
    """Write an 8-bit binary PGM (P5), rows as given (top first)."""
    img = np.ascontiguousarray(img, dtype=np.uint8)
    header = f"P5\n# CREATOR: gpp_sim\n{img.shape[1]} {img.shape[0]}\n255\n".encode()
    with open(path, "wb") as fh:
        fh.write(header)
        fh.write(img.tobytes())


# ---------------------------------------------------------------------- MovingAI
def load_movingai(path: Path, *, resolution: float = 1.0) -> OccupancyMap:
    """MovingAI grid: passable ``.GS``, blocked ``@OTW``; first text row is the top."""
    where = str(path)
    _check_resolution(resolution, where)
    try:
        text = path.read_text(encoding="ascii")
    except UnicodeDecodeError:
        raise MapError(f"{where}: MovingAI map must be ASCII text") from None
    except OSError as exc:
        raise MapError(f"{where}: cannot read ({exc.strerror or exc})") from None
    lines = text.splitlines()
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        parts = lines[i].split()
        if len(parts) == 2:
            header[parts[0].lower()] = parts[1]
        elif parts:
            raise MapError(f"{where}: line {i + 1}: expected 'key value' header or 'map', got {lines[i][:40]!r}")
        i += 1
    if i >= len(lines):
        raise MapError(f"{where}: missing 'map' line after the header (type/height/width)")
    try:
        h, w = int(header["height"]), int(header["width"])
    except KeyError as exc:
        raise MapError(f"{where}: header lacks '{exc.args[0]}'") from None
    except ValueError:
        raise MapError(f"{where}: header height/width must be integers") from None
    if h <= 0 or w <= 0:
        raise MapError(f"{where}: height and width must be > 0, got {h} x {w}")
    rows = lines[i + 1: i + 1 + h]
    if len(rows) < h:
        raise MapError(f"{where}: expected {h} map rows, found {len(rows)}")
    data = np.empty((h, w), dtype=np.int8)
    for r, line in enumerate(rows):
        if len(line) < w:
            raise MapError(f"{where}: line {i + 2 + r}: row has {len(line)} cells, expected {w}")
        chars = np.frombuffer(line[:w].encode("ascii"), dtype=np.uint8)
        row = np.full(w, -2, dtype=np.int8)
        row[np.isin(chars, np.frombuffer("".join(MOVINGAI_PASSABLE).encode(), np.uint8))] = FREE
        row[np.isin(chars, np.frombuffer("".join(MOVINGAI_BLOCKED).encode(), np.uint8))] = OCCUPIED
        bad = np.flatnonzero(row == -2)
        if bad.size:
            raise MapError(f"{where}: line {i + 2 + r}, column {bad[0]}: unknown terrain {chr(chars[bad[0]])!r} "
                           "(passable . G S, blocked @ O T W)")
        data[h - 1 - r] = row
    frame = GridFrame(w, h, float(resolution), 0.0, 0.0)
    return OccupancyMap(data, frame, where, "trinary")
